"""Gun accessibility at a weld: which orientations of the whole gun are clear, and which one
to use.

At a weld the TCP is at the joint and the electrode axis (the TCP z axis) is within
``tilt_max`` of ``-normal``, so the fixed tip sits on the normal side and the moving tip on
the other side of the sheet; with ``flip`` (the default) also within ``tilt_max`` of
``+normal``: the gun closes on the sheets from the other side (a spot weld can be made from
either side, and joint files often carry an arbitrary normal sign). The search turns the gun
about its axis over the full turn (``rotations`` steps) for the untilted axis and for each
tilt ring (``tilt_rings`` rings up to ``tilt_max``, ``tilt_directions`` directions each), and
tests every candidate with exact
mesh-mesh queries (:mod:`weldpath.environment.collision`) under the gun rule
(:mod:`weldpath.environment.rules`): the open gun and the closed gun (moving parts shifted
by ``-opening``) both.

:func:`search_weld` gives every candidate's verdict (:class:`WeldCandidates`);
:func:`choose_pose` picks one by clearance margin and continuity with the previous weld's
pose; :func:`gun_access` does both for a list of welds along a route.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from weldpath.environment import rules
from weldpath.environment.collision import Collider, Hits, TriangleSet
from weldpath.errors import ParameterError
from weldpath.model.plan import REASON_GUN
from weldpath.util.builder import check_types

log = logging.getLogger(__name__)

__all__ = [
    "UNREACHABLE_REASON",
    "GunAccess",
    "GunAccessParams",
    "GunScene",
    "WeldCandidates",
    "candidate_rotations",
    "choose_pose",
    "free_intervals",
    "gun_access",
    "prepare_gun_scene",
    "search_weld",
    "search_welds",
    "verify_weld_pose",
]

#: The reason of a weld no candidate orientation reaches (issue 15).
UNREACHABLE_REASON = REASON_GUN


@dataclass(frozen=True)
class GunAccessParams:
    """How the gun's orientation at a weld is searched and chosen.

    Attributes
    ----------
    rotations
        Steps about the electrode axis over the full turn (36: every 10 degrees; issue 15).
    tilt_max
        Half-angle of the tilt cone of the axis round ``-normal``, degrees (issue 15: default 0,
        up to about 20; at most 45 here).
    tilt_rings, tilt_directions
        Tilt rings between 0 and ``tilt_max`` (evenly, the last at ``tilt_max``) and tilt
        directions per ring (4: 1 + 4 = 5 axes with one ring, the 36 x 5 of issue 15).
    gun_clearance
        Distance every part but the tips keeps from the workpiece, mm (issue 15: 5).
    exempt_radius
        Radius of the exempt zone round the weld point where the tips may touch, mm (at most
        25; 10 holds a 13-16 mm cap closed on the sheet with its edge inside).
    approach
        Distance of the pre-position from the weld pose, mm (the straight approach and
        retract moves of the open gun).
    margin_cap
        Margins above this (mm beyond ``gun_clearance``) count as equal in the choice: more
        room than that is not worth a turn of the gun.
    turn_weight
        mm of margin a 1-degree turn from the previous weld's orientation is worth (0.02: a
        90-degree turn is worth 1.8 mm, so a roomier pose wins over a small turn).
    flip
        Also search the electrode axis round ``+normal`` (the gun on the other side of the
        sheets). Not in issue 15, whose axis is round ``-normal``: on ``biw`` (two-sided
        flanges pick their normal's side at random) it raises the C-gun's reachable welds
        from 42 to 60 of 970, and neighbours on one flange no longer flip the gun over.
    flip_weight
        mm of margin a reversal of the electrode axis from the previous weld's costs in the
        choice (default ``margin_cap``: the gun turns over between neighbours only where its
        side is blocked or much tighter; a leg that turns the gun over beside a flange rarely
        proves clear).
    """

    rotations: int = 36
    tilt_max: float = 0.0
    tilt_rings: int = 1
    tilt_directions: int = 4
    gun_clearance: float = 5.0
    exempt_radius: float = 10.0
    approach: float = 50.0
    margin_cap: float = 20.0
    turn_weight: float = 0.02
    flip: bool = True
    flip_weight: float = 20.0

    def __post_init__(self) -> None:
        check_types(self)
        if not 1 <= self.rotations <= 3600:
            raise ParameterError(f"rotations must be in 1..3600, got {self.rotations}")
        if not 0 <= self.tilt_max <= 45:
            raise ParameterError(f"tilt_max must be in [0, 45] degrees, got {self.tilt_max:g}")
        if not 1 <= self.tilt_rings <= 20 or not 1 <= self.tilt_directions <= 72:
            raise ParameterError("tilt_rings must be in 1..20 and tilt_directions in 1..72")
        if not 0 <= self.gun_clearance <= 1000:
            raise ParameterError(
                f"gun_clearance must be in [0, 1000] mm, got {self.gun_clearance:g}"
            )
        if not 0 < self.exempt_radius <= rules.MAX_EXEMPT_RADIUS:
            raise ParameterError(
                f"exempt_radius must be in (0, {rules.MAX_EXEMPT_RADIUS:g}] mm, got "
                f"{self.exempt_radius:g}"
            )
        if not 0 < self.approach <= 10000:
            raise ParameterError(f"approach must be in (0, 10000] mm, got {self.approach:g}")
        if self.margin_cap <= 0 or self.turn_weight < 0 or self.flip_weight < 0:
            raise ParameterError("margin_cap must be > 0, turn_weight and flip_weight >= 0")


@dataclass(frozen=True, eq=False)
class GunScene:
    """A gun prepared against a workpiece: the workpiece BVH (built once) and the gun's
    triangle sets in its TCP frame, open and closed (``structure``: every part but the tips;
    ``tips``: the tips), labelled by gun part."""

    collider: Collider
    structure: TriangleSet
    tips: TriangleSet
    part_names: tuple[str, ...]
    tip_reach: float  #: largest distance of a tip point from the TCP, open or closed, mm
    open_structure: TriangleSet  #: the open gun only (moves between welds)
    open_tips: TriangleSet
    radius: float  #: largest distance of any gun point from the TCP, mm
    #: Triangle sets of single gun parts (:meth:`gun_part_set`), built once per scene: the
    #: weld pose check and the closing stroke asked for the same parts at every weld and
    #: built their BVHs each time (a C-gun plan and its check: about 1,800 builds).
    _parts: dict[tuple[Any, ...], tuple[object, TriangleSet]] = dataclasses.field(
        default_factory=dict, repr=False
    )

    def gun_part_set(
        self, gun: object, key: tuple[Any, ...], make: Callable[[], TriangleSet]
    ) -> TriangleSet:
        """The triangle set ``make()`` builds from ``gun`` (the gun this scene was prepared
        with) for ``key``, built the first time it is asked for."""
        kept = self._parts.get(key)
        if kept is not None and kept[0] is gun:
            return kept[1]
        made = make()
        self._parts[key] = (gun, made)
        return made


def prepare_gun_scene(
    gun: object, triangles: np.ndarray, mesh_index: np.ndarray | None, names: Sequence[str]
) -> GunScene:
    """Build the BVHs of the workpiece (``mesh_index`` into ``names``: the input mesh of each
    triangle) and of ``gun`` (a :class:`weldpath.inputs.gun.Gun`)."""
    from weldpath.inputs.gun import Gun

    assert isinstance(gun, Gun)
    collider = Collider.of_workpiece(triangles, mesh_index, names)
    open_, closed = gun.in_tcp_frame(), gun.in_tcp_frame(closed=True)
    s_tri: list[np.ndarray] = []
    s_lab: list[np.ndarray] = []
    t_tri: list[np.ndarray] = []
    t_lab: list[np.ndarray] = []
    os_tri: list[np.ndarray] = []
    os_lab: list[np.ndarray] = []
    ot_tri: list[np.ndarray] = []
    ot_lab: list[np.ndarray] = []
    for i, p in enumerate(gun.parts):
        part = open_[p.start : p.stop]
        (ot_tri if p.tip else os_tri).append(part)
        (ot_lab if p.tip else os_lab).append(np.full(len(part), i, dtype=np.int32))
        copies = [open_[p.start : p.stop]] + ([closed[p.start : p.stop]] if p.moving else [])
        for c in copies:
            (t_tri if p.tip else s_tri).append(c)
            (t_lab if p.tip else s_lab).append(np.full(len(c), i, dtype=np.int32))
    names_ = gun.part_names()

    def tset(tri: list[np.ndarray], lab: list[np.ndarray]) -> TriangleSet:
        if not tri:
            return TriangleSet(np.zeros((0, 3, 3)), np.zeros(0, np.int32), names_)
        return TriangleSet(np.concatenate(tri), np.concatenate(lab), names_)

    tips = tset(t_tri, t_lab)
    reach = (
        float(np.linalg.norm(tips.triangles.reshape(-1, 3), axis=1).max())
        if len(tips.triangles)
        else 0.0
    )
    radius = float(np.linalg.norm(open_.reshape(-1, 3), axis=1).max())
    return GunScene(
        collider,
        tset(s_tri, s_lab),
        tips,
        names_,
        reach,
        tset(os_tri, os_lab),
        tset(ot_tri, ot_lab),
        radius,
    )


# -- candidates -------------------------------------------------------------------------------


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * (kx @ kx)


def base_frame(normal: np.ndarray) -> np.ndarray:
    """The untilted weld frame at rotation 0: z = -normal, x the part's x axis (else y)
    projected onto the sheet plane (the convention of the weld poses, docs/robot-programs.md)."""
    z = -np.asarray(normal, dtype=np.float64)
    z = z / np.linalg.norm(z)
    ref = np.array([1.0, 0.0, 0.0]) if abs(float(z[0])) <= 0.9 else np.array([0.0, 1.0, 0.0])
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclass(frozen=True)
class Candidates:
    """The candidate orientations of one weld: (k, 3, 3) rotations and, per candidate, the
    rotation about the axis, the tilt and the tilt direction (degrees) and the rotation
    index."""

    rotations: np.ndarray
    angle: np.ndarray
    tilt: np.ndarray
    tilt_direction: np.ndarray
    rotation_index: np.ndarray
    #: per candidate, True where the axis is round ``+normal`` (``flip``), angles measured
    #: in that side's frame (:func:`base_frame` of ``-normal``)
    flipped: np.ndarray


def candidate_rotations(normal: np.ndarray, params: GunAccessParams) -> Candidates:
    """Every orientation the search tries at a weld with unit ``normal``: the untilted axis
    first, then each tilt ring, each with ``params.rotations`` turns about the axis; with
    ``params.flip`` then the same round ``+normal``."""
    one = _side_candidates(np.asarray(normal, dtype=np.float64), params, False)
    if not params.flip:
        return one
    other = _side_candidates(-np.asarray(normal, dtype=np.float64), params, True)
    return Candidates(
        *(
            np.concatenate([getattr(one, f.name), getattr(other, f.name)])
            for f in dataclasses.fields(Candidates)
        )
    )


def _side_candidates(normal: np.ndarray, params: GunAccessParams, flipped: bool) -> Candidates:
    """The candidates round ``-normal`` (:func:`candidate_rotations`, one side)."""
    r0 = base_frame(normal)
    tilts: list[tuple[float, float]] = [(0.0, 0.0)]
    if params.tilt_max > 0:
        for ring in range(1, params.tilt_rings + 1):
            t = params.tilt_max * ring / params.tilt_rings
            tilts += [
                (t, 360.0 * d / params.tilt_directions) for d in range(params.tilt_directions)
            ]
    step = 360.0 / params.rotations
    k = np.arange(params.rotations)
    a = np.radians(k * step)
    spin = np.zeros((params.rotations, 3, 3))
    spin[:, 0, 0], spin[:, 0, 1] = np.cos(a), -np.sin(a)
    spin[:, 1, 0], spin[:, 1, 1] = np.sin(a), np.cos(a)
    spin[:, 2, 2] = 1.0
    rots = []
    for t, phi in tilts:
        f = math.radians(phi)
        tilt_r = _axis_rotation(np.array([-math.sin(f), math.cos(f), 0.0]), math.radians(t))
        rots.append((r0 @ tilt_r) @ spin)
    n = len(tilts)
    return Candidates(
        np.concatenate(rots),
        np.tile(k * step, n),
        np.repeat([t for t, _ in tilts], params.rotations),
        np.repeat([phi for _, phi in tilts], params.rotations),
        np.tile(k, n).astype(np.int64),
        np.full(n * params.rotations, flipped),
    )


@dataclass(frozen=True)
class WeldCandidates:
    """The verdict on every candidate orientation of one weld.

    ``clear``: the gun rule holds; ``margin``: for clear candidates, the smallest distance of
    a non-tip part minus ``gun_clearance``, capped at ``margin_cap`` (nan elsewhere);
    ``best_clearance``, ``part``, ``obstacle``: when none is clear, the largest distance of the
    gun (non-tip parts) found, the gun part that sets it (or that touches, where every
    candidate penetrates) and the workpiece mesh it hits.
    """

    position: np.ndarray
    candidates: Candidates
    clear: np.ndarray
    margin: np.ndarray
    best_clearance: float
    part: str | None
    obstacle: str | None

    def poses(self) -> np.ndarray:
        """(k, 4, 4) TCP poses of the candidates."""
        n = len(self.clear)
        t = np.tile(np.eye(4), (n, 1, 1))
        t[:, :3, :3] = self.candidates.rotations
        t[:, :3, 3] = self.position
        return t


def _poses(rotations: np.ndarray, position: np.ndarray) -> np.ndarray:
    t = np.tile(np.eye(4), (len(rotations), 1, 1))
    t[:, :3, :3] = rotations
    t[:, :3, 3] = position
    return t


def search_weld(
    scene: GunScene, position: np.ndarray, normal: np.ndarray, params: GunAccessParams
) -> WeldCandidates:
    """Test every candidate orientation of the gun at one weld (module docstring)."""
    p = np.asarray(position, dtype=np.float64)
    cand = candidate_rotations(np.asarray(normal, dtype=np.float64), params)
    poses = _poses(cand.rotations, p)
    k = len(poses)
    col = scene.collider
    need_s, need_t = rules.gun_weld_needs(params.gun_clearance)
    s_hit = col.collide(scene.structure, poses, need_s)
    margin = np.full(k, np.nan)
    clear = ~s_hit.hit
    idx = np.flatnonzero(clear)
    if len(idx):  # the tips, against the workpiece round the weld with the exempt ball cut out
        local = col.local(p, scene.tip_reach + need_t + 1.0, params.exempt_radius)
        t_hit = local.collide(scene.tips, poses[idx], need_t)
        clear[idx[t_hit.hit]] = False
        if t_hit.hit.all():
            i = int(np.argmax(t_hit.hit))
            return WeldCandidates(
                p,
                cand,
                clear,
                margin,
                0.0,
                scene.tips.name_of(int(t_hit.moving_triangle[i])),
                local.fixed.name_of(int(t_hit.fixed_triangle[i])),
            )
        idx = idx[~t_hit.hit]
        far = col.collide(scene.structure, poses[idx], need_s + params.margin_cap)
        margin[idx] = params.margin_cap
        near = idx[far.hit]
        if len(near):
            d = col.distance(scene.structure, poses[near])[0]
            margin[near] = np.minimum(d - need_s, params.margin_cap)
        return WeldCandidates(p, cand, clear, margin, math.nan, None, None)
    return _blocked(scene, p, cand, poses, params, s_hit)


#: Exact distances computed per blocked weld, for the candidates with the largest lower
#: bounds on their distance.
_EXACT = 12


def _blocked(
    scene: GunScene,
    p: np.ndarray,
    cand: Candidates,
    poses: np.ndarray,
    params: GunAccessParams,
    s_hit: Hits,
) -> WeldCandidates:
    """No candidate's structure keeps the clearance: the best clearance found (the largest
    exact distance over the :data:`_EXACT` candidates with the largest lower bounds from the
    clearance query) and the part and mesh it hits; where all of those touch, the part most
    often in contact over every candidate."""
    col = scene.collider
    k = len(poses)
    clear, margin = np.zeros(k, dtype=bool), np.full(k, np.nan)
    top = np.argsort(-s_hit.lower_bound, kind="stable")[:_EXACT]
    d, gt, wt = col.distance(scene.structure, poses[top])
    b = int(np.argmax(d))
    if d[b] > 0:
        return WeldCandidates(
            p,
            cand,
            clear,
            margin,
            float(d[b]),
            scene.structure.name_of(int(gt[b])),
            col.fixed.name_of(int(wt[b])),
        )
    parts = Counter(scene.structure.name_of(int(t)) for t in s_hit.moving_triangle)
    part = parts.most_common(1)[0][0]
    obst = Counter(
        col.fixed.name_of(int(w))
        for g, w in zip(s_hit.moving_triangle, s_hit.fixed_triangle)
        if scene.structure.name_of(int(g)) == part
    ).most_common(1)[0][0]
    return WeldCandidates(p, cand, clear, margin, 0.0, part, obst)


# -- choice -----------------------------------------------------------------------------------


def rotation_angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle of the rotation taking ``a`` (3, 3) to each of ``b`` (k, 3, 3), degrees."""
    tr = np.einsum("ij,kij->k", a, np.atleast_3d(b).reshape(-1, 3, 3))
    return np.degrees(np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0)))


def choose_pose(
    w: WeldCandidates, previous: np.ndarray | None, params: GunAccessParams
) -> int | None:
    """Index of the chosen clear candidate, or ``None``: the largest capped margin minus
    ``turn_weight`` per degree of turn from ``previous`` (the last weld's 3x3 rotation, if
    any) and ``flip_weight`` where the electrode axis reverses from the previous one's; ties
    go to the larger margin, then to the first candidate."""
    idx = np.flatnonzero(w.clear)
    if len(idx) == 0:
        return None
    m = w.margin[idx]
    if previous is None:
        score = m
    else:
        rot = w.candidates.rotations[idx]
        score = m - params.turn_weight * rotation_angle_deg(previous, rot)
        score = score - params.flip_weight * (rot[:, :, 2] @ previous[:, 2] < 0.0)
    best = np.flatnonzero(score >= score.max() - 1e-9)
    return int(idx[best[np.argmax(m[best])]])


def free_intervals(w: WeldCandidates, rotations: int) -> tuple[tuple[float, float], ...]:
    """The free rotation angles about the axis (clear at some tilt) merged into contiguous
    intervals ``(start, end)`` of sample angles, degrees; an interval across 0 ends above 360;
    every angle free gives ``((0, 360),)``."""
    free = np.zeros(rotations, dtype=bool)
    free[w.candidates.rotation_index[w.clear]] = True
    step = 360.0 / rotations
    if free.all():
        return ((0.0, 360.0),)
    if not free.any():
        return ()
    start = int(np.flatnonzero(~free)[0]) + 1  # begin just after a blocked angle
    out: list[tuple[float, float]] = []
    run: int | None = None
    for j in range(rotations + 1):
        k = (start + j) % rotations
        if j < rotations and free[k]:
            if run is None:
                run = start + j
        elif run is not None:
            a, b = run % rotations, run % rotations + (start + j - 1 - run)
            out.append((a * step, b * step))
            run = None
    return tuple(sorted(out))


@dataclass(frozen=True)
class GunAccess:
    """The gun at one weld.

    ``pose``: the chosen TCP pose (4x4, part frame) or ``None``; ``margin``: its clearance
    margin beyond ``gun_clearance``, mm (exact distance, not capped); ``rotation``, ``tilt``,
    ``tilt_direction``: its angles, degrees, in its side's frame; ``free_intervals``: the free
    rotation angles of its side (:func:`free_intervals`), ``free_degrees`` their total
    (samples x step); ``reason``, ``best_clearance``, ``part``, ``obstacle``: why a weld is
    unreachable.
    """

    id: str
    pose: np.ndarray | None
    margin: float
    rotation: float
    tilt: float
    tilt_direction: float
    free_intervals: tuple[tuple[float, float], ...]
    free_degrees: float
    clear_candidates: int
    candidates: int
    reason: str | None = None
    best_clearance: float = math.nan
    part: str | None = None
    obstacle: str | None = None
    flipped: bool = False  #: the axis is round ``+normal`` (``GunAccessParams.flip``)
    #: the straight approach chosen for ``pose`` upstream (the arm's reach stage tests the
    #: arm along it), which the gun stage then keeps; ``None``: the gun stage chooses it
    move: Any = None

    @property
    def reachable(self) -> bool:
        return self.pose is not None

    @property
    def position(self) -> np.ndarray | None:
        return None if self.pose is None else self.pose[:3, 3].copy()

    @property
    def quaternion(self) -> np.ndarray | None:
        """The chosen pose's rotation (w, x, y, z), w >= 0."""
        from weldpath.inputs.gun.model import quaternion_of_matrix

        return None if self.pose is None else quaternion_of_matrix(self.pose[:3, :3])


def summarise(
    scene: GunScene,
    joint_id: str,
    w: WeldCandidates,
    choice: int | None,
    params: GunAccessParams,
) -> GunAccess:
    """The :class:`GunAccess` of weld ``joint_id`` for candidate ``choice`` of ``w`` (the free
    rotations are those of the chosen candidate's side)."""
    c = w.candidates
    side = w if choice is None else _one_side(w, bool(c.flipped[choice]))
    intervals = free_intervals(side, params.rotations)
    n_free = len(np.unique(side.candidates.rotation_index[side.clear]))
    free_deg = n_free * 360.0 / params.rotations
    if choice is None:
        return GunAccess(
            joint_id,
            None,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            intervals,
            free_deg,
            0,
            len(w.clear),
            UNREACHABLE_REASON,
            w.best_clearance,
            w.part,
            w.obstacle,
        )
    pose = w.poses()[choice]
    d = float(scene.collider.distance(scene.structure, pose[None])[0][0])
    return GunAccess(
        joint_id,
        pose,
        d - params.gun_clearance,
        float(c.angle[choice]),
        float(c.tilt[choice]),
        float(c.tilt_direction[choice]),
        intervals,
        free_deg,
        int(w.clear.sum()),
        len(w.clear),
        flipped=bool(c.flipped[choice]),
    )


def _one_side(w: WeldCandidates, flipped: bool) -> WeldCandidates:
    """The candidates of ``w`` on one side (axis round ``+normal`` if ``flipped``)."""
    keep = w.candidates.flipped == flipped
    c = w.candidates
    sub = Candidates(*(getattr(c, f.name)[keep] for f in dataclasses.fields(Candidates)))
    return dataclasses.replace(w, candidates=sub, clear=w.clear[keep], margin=w.margin[keep])


@dataclass(frozen=True)
class PoseVerdict:
    """The gun rule at one weld pose, part by part: ``distances`` (per gun part, mm: the
    smaller of open and closed; the tips' to the workpiece with the exempt ball cut out),
    ``clear``, the ``margin`` (smallest distance beyond what a part must keep) and the
    ``part`` that sets it, with the workpiece mesh nearest it."""

    clear: bool
    margin: float
    part: str
    obstacle: str
    distances: dict[str, float]


def _part_set(scene: GunScene, gun: Any, i: int, closed: bool) -> TriangleSet:
    """Gun part ``i``'s triangles in the TCP frame, open or ``closed``, built once per scene
    (:meth:`GunScene.gun_part_set`)."""

    def make() -> TriangleSet:
        p = gun.parts[i]
        tri = gun.in_tcp_frame(closed=closed)[p.start : p.stop]
        return TriangleSet(tri, np.full(len(tri), i, dtype=np.int32), gun.part_names())

    return scene.gun_part_set(gun, ("part", i, closed), make)


def verify_weld_pose(
    scene: GunScene, gun: object, pose: np.ndarray, weld: np.ndarray, params: GunAccessParams
) -> PoseVerdict:
    """Check the gun at the weld pose ``pose`` (4x4) part by part with exact distances and
    :func:`~weldpath.environment.rules.gun_margins` (for ``weldpath check``: independent of
    the search's shortcuts, the security-margin queries and the capped margins)."""
    from weldpath.inputs.gun import Gun

    assert isinstance(gun, Gun)
    col = scene.collider
    local = col.local(
        np.asarray(weld, float), scene.tip_reach + rules.TOUCH + 1.0, params.exempt_radius
    )
    dist, obst = [], []
    for i, p in enumerate(gun.parts):
        target = local if p.tip else col
        best, where = math.inf, ""
        for closed in (False, True) if p.moving else (False,):
            d, _, wt = target.distance(_part_set(scene, gun, i, closed), pose[None])
            if d[0] < best:
                best, where = float(d[0]), target.fixed.name_of(int(wt[0])) if wt[0] >= 0 else ""
        dist.append(best)
        obst.append(where)
    need = rules.gun_required(np.array([p.tip for p in gun.parts]), params.gun_clearance)
    m, part = rules.gun_margins(np.array([dist]), need)
    j = int(part[0])
    return PoseVerdict(
        bool(m[0] >= 0),
        float(m[0]),
        gun.parts[j].name,
        obst[j],
        {p.name: d for p, d in zip(gun.parts, dist)},
    )


_WORKER: dict[str, object] = {}

#: Below this many welds per worker :func:`search_welds` stays in this process: each worker
#: rebuilds the workpiece's and the gun's BVHs. On a C-gun flange, 2 cores: 6 welds took
#: 0.12-0.16 s either way, but 0.13-0.14 s of CPU here against 0.22-0.25 s with 2 workers;
#: 12 welds 0.43-0.49 s here against 0.30-0.31 s with 2.
SERIAL_PER_WORKER = 4


def _init_worker(
    gun: object, triangles: np.ndarray, mesh_index: np.ndarray | None, names: tuple[str, ...]
) -> None:
    _WORKER["scene"] = prepare_gun_scene(gun, triangles, mesh_index, names)


def _search_chunk(
    positions: np.ndarray, normals: np.ndarray, params: GunAccessParams
) -> list[WeldCandidates]:
    scene = _WORKER["scene"]
    assert isinstance(scene, GunScene)
    return [search_weld(scene, p, n, params) for p, n in zip(positions, normals)]


def search_welds(
    scene: GunScene,
    positions: np.ndarray,
    normals: np.ndarray,
    params: GunAccessParams,
    workers: int = 1,
    gun: object | None = None,
) -> list[WeldCandidates]:
    """:func:`search_weld` for every weld, in ``workers`` processes (each builds its own
    BVHs from ``gun`` and the scene's workpiece: coal holds the GIL, so threads do not help).
    The result does not depend on ``workers``."""
    pos, nor = np.asarray(positions, float), np.asarray(normals, float)
    if workers <= 1 or len(pos) < SERIAL_PER_WORKER * workers or gun is None:
        return [search_weld(scene, p, n, params) for p, n in zip(pos, nor)]
    from concurrent.futures import ProcessPoolExecutor

    from weldpath.util.pool import pool_context

    fixed = scene.collider.fixed
    chunks = np.array_split(np.arange(len(pos)), workers * 4)
    with ProcessPoolExecutor(
        workers,
        mp_context=pool_context(),
        initializer=_init_worker,
        initargs=(gun, fixed.triangles, fixed.label, fixed.names),
    ) as ex:
        parts = ex.map(
            _search_chunk,
            [pos[c] for c in chunks],
            [nor[c] for c in chunks],
            [params] * len(chunks),
        )
        return [w for part in parts for w in part]


def gun_access(
    scene: GunScene,
    ids: Sequence[str],
    positions: np.ndarray,
    normals: np.ndarray,
    params: GunAccessParams,
    previous: np.ndarray | None = None,
    workers: int = 1,
    gun: object | None = None,
) -> list[GunAccess]:
    """Search and choose the gun pose at every weld, in the given order (the route's): each
    choice continues from the previous reachable weld's rotation (``previous``: the one
    before the first, e.g. home). ``workers`` > 1 (with ``gun``, the scene's gun) searches in
    that many processes. Returns one :class:`GunAccess` per weld, in order."""
    found = search_welds(scene, positions, normals, params, workers, gun)
    out = []
    prev = previous
    for jid, w in zip(ids, found):
        choice = choose_pose(w, prev, params)
        acc = summarise(scene, jid, w, choice, params)
        if acc.pose is not None:
            prev = acc.pose[:3, :3]
        out.append(acc)
    log.info("gun access: %d of %d welds reachable", sum(a.reachable for a in out), len(out))
    return out
