"""Collisions of the robot arm's links and of the gun on its flange, with the workpiece and
with the arm itself (issue 16, items 3 and 7), on coal.

:class:`ArmScene` holds the coal geometry of every *body*: the base link and the six moved
links (their URDF collision meshes, :func:`weldpath.inputs.robot.collision_meshes`), and the
gun mesh mounted on the flange through ``gun_mount``. The workpiece is the gun stage's coal
collider (:class:`weldpath.environment.collision.Collider`), not a second copy. Link frames
come from :meth:`RobotModel.joint_frames` (base link frame, mm); ``base`` puts the base link
in the part frame.

**Links are solid.** Each link is checked as the convex hulls of its collision mesh's
connected pieces (coal ``Convex``): exact for the built-in robots, whose envelopes are
cylinders; a concave piece of a user's mesh is checked by its hull, which only errs on the
safe side. Solid pieces see a piece of the part wholly inside a link (a mesh-mesh query does
not), and their distances are signed (negative: penetration depth). The gun stays a mesh,
as the gun stage checks it (its throat is open: a hull would fill it).

* :meth:`ArmScene.distances`: per joint vector, the least distance of the arm links and of the
  gun to the part, and the least distance between checked pairs of bodies.
* :meth:`ArmScene.clear`: the arm rule (:func:`weldpath.environment.rules.arm_needs`) at joint
  vectors: links ``arm_clearance`` from the part, checked pairs ``self_clearance`` apart, the
  gun (unless exempt) ``gun_clearance`` from the part (the gun rule away from welds).
* :meth:`ArmScene.segment_clear`: the straight joint-space segment ``q0 -> q1``, sampled at
  most ``max_step_deg`` per axis apart and proven clear *between* the samples by conservative
  advancement with a bound on every body's displacement (docs/robot-arm.md, "Arm
  collisions"); a stretch that is halved gets values of its unproven constraints only.
* :meth:`ArmScene.pair_gaps`: the broad phase of the self pairs (bounding spheres' gaps, a
  lower bound of each pair's distance): a pair farther apart than a query's margin needs no
  coal query, in ``segment_clear`` and in ``distances(within=...)`` alike.

**Excluded pairs** (MoveIt's allowed-collision matrix, computed once from the model, with the
rules of its setup assistant, plus one of weldpath's): bodies adjacent in the chain (base-link
1, link k-link k+1, link 6-gun); links with one link between them (link k-link k+2: the
upper arm and forearm across the elbow, the forearm and link 6 across the wrist; their relative
motion is the joints between them, whose limits the maker set so those links clear each
other, while the built-in envelopes, cylinders round each joint, overlap there at most elbow
angles: on the IRB 6700 links 2 and 4 touch at 68 of 73 elbow angles, so every pose would be
refused); pairs in contact at the zero joint vector (the model's reference pose: their
envelopes overlap by design, as an elbow's do); and pairs in contact in at least
:data:`ACM_FRACTION` of ``acm_samples`` random joint vectors inside the limits (they always
touch, as a wrist's envelopes do). Pairs never seen in contact stay checked (MoveIt drops
those too, for speed; that is not safe for a new path).

A user's URDF may have no collision geometry for some links: those links are not checked
(logged once per scene).
"""

from __future__ import annotations

import functools
import itertools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from weldpath.environment import rules
from weldpath.environment.collision import Collider, TriangleSet, require_coal
from weldpath.errors import ParameterError
from weldpath.inputs.robot.model import N_AXES, RobotModel
from weldpath.util.builder import check_types

log = logging.getLogger(__name__)

__all__ = [
    "GUN",
    "TORCH",
    "ArmCollisionParams",
    "ArmDistances",
    "ArmScene",
    "GunZones",
    "SegmentVerdict",
    "convex_pieces",
    "displacement_bounds",
    "torch_vertices",
]

#: The gun's body name.
GUN = "gun"
#: The point torch's body name (without a gun: :func:`torch_vertices`).
TORCH = "torch"
#: Sides of the polygon the torch's round body is circumscribed by.
TORCH_SIDES = 24
#: Shortest stretch the bisection goes down to, mm of the largest body displacement: a stretch
#: that short that still cannot be proven clear is a fault.
MIN_STRETCH = 1e-3
#: mm beyond need + one step's displacement within which a segment's samples get exact
#: distances; farther bodies count as that far (a lower bound, which is all the proof needs).
_LOOK = 10.0
#: Links at most this many joints apart are not checked against each other: adjacent links
#: (1), and links with one link between them (2: upper arm and forearm across the elbow,
#: forearm and flange across the wrist), whose relative motion is the one or two joints
#: between them, inside the limits the maker set so that those links clear each other; the
#: built-in envelopes overlap round the shared joint housing there (module docstring).
NEAR_LINKS = 2
#: A pair in contact in at least this share of the random joint vectors is excluded (MoveIt's
#: setup assistant: 0.95).
ACM_FRACTION = 0.95
#: Samples evaluated at a time along a segment (a fault stops the work at its chunk).
_CHUNK = 24


@dataclass(frozen=True)
class ArmCollisionParams:
    """The arm's collision rule and how segments are checked.

    Attributes
    ----------
    arm_clearance
        Distance every arm link keeps from the workpiece, mm
        (:data:`weldpath.environment.rules.ARM_CLEARANCE`: 10, weldpath's choice: the
        envelopes are generous already; 10 mm absorbs a real controller's path deviation,
        cable dress and the part's placement tolerance).
    self_clearance
        Distance between checked pairs of bodies, mm (0: they must not touch).
    max_step_deg
        Largest step per axis between samples of a joint-space segment, degrees (issue 16:
        0.5).
    gun_clearance
        What the gun keeps from the part away from welds, mm (the gun rule's
        ``gun_clearance``, :class:`weldpath.environment.gun_access.GunAccessParams`: 5).
    acm_samples
        Random joint vectors (inside the limits) the excluded pairs are found from: a pair
        in contact in all of them is excluded.
    torch_radius
        Radius of the point torch's body, mm (without a gun the torch is a solid from the
        flange to the TCP, :func:`torch_vertices`): 15, a typical MIG torch's gooseneck and
        gas nozzle (22-25 mm across) with room for its cable dress.
    torch_taper
        Length of the torch's tip cone, mm: the body narrows from ``torch_radius`` to a
        point at the TCP over the last 30 mm (the nozzle and contact tip).
    torch_exempt
        The exempt ball round a weld for the torch, mm: near a weld the torch is measured
        against the part with this ball cut out (5: the tip's last few mm touch the weld).
    torch_clearance
        What the torch keeps from the part away from the welds, mm (2: below the grid's
        5 mm clearance of the TCP path, whose point the torch's tip is, so a tip the grid
        proved is not refused on its cone's flank; no contact).
    """

    arm_clearance: float = rules.ARM_CLEARANCE
    self_clearance: float = rules.SELF_CLEARANCE
    max_step_deg: float = 0.5
    gun_clearance: float = 5.0
    acm_samples: int = 200
    torch_radius: float = 15.0
    torch_taper: float = 30.0
    torch_exempt: float = 5.0
    torch_clearance: float = 2.0

    def __post_init__(self) -> None:
        check_types(self)
        for name in (
            "arm_clearance",
            "self_clearance",
            "gun_clearance",
            "torch_radius",
            "torch_taper",
            "torch_exempt",
            "torch_clearance",
        ):
            v = getattr(self, name)
            if not 0 <= v <= 1000:
                raise ParameterError(f"arm collision {name} must be in [0, 1000] mm, got {v:g}")
        if not 0 < self.max_step_deg <= 10:
            raise ParameterError(
                f"arm collision max_step_deg must be in (0, 10] degrees, got {self.max_step_deg:g}"
            )
        if not 1 <= self.acm_samples <= 100000:
            raise ParameterError(
                f"arm collision acm_samples must be in 1..100000, got {self.acm_samples}"
            )


@dataclass(frozen=True, eq=False)
class ArmDistances:
    """Per joint vector (N rows), mm; ``inf`` where there is nothing to measure. Distances
    of the links (solid convex pieces) are signed: negative is the depth of penetration; the
    gun's (a mesh) are 0 on contact.

    Attributes
    ----------
    arm
        Least distance of the arm links (base and the six moved links) to the part.
    arm_body
        The body (index into ``bodies``) that sets ``arm``; -1 when nothing is measured.
    arm_piece
        The workpiece mesh (index into ``pieces``) nearest that body; -1 likewise.
    gun, gun_piece
        The gun's distance to the part and the nearest workpiece mesh (``inf``, -1 without a
        gun).
    self_distance
        Least distance between two bodies of a checked pair.
    self_pair
        (N, 2) the pair that sets it (indices into ``bodies``; -1 when none is checked).
    bodies, pieces
        Names of the bodies (base link, links, ``gun``) and of the workpiece meshes.
    """

    arm: np.ndarray
    arm_body: np.ndarray
    arm_piece: np.ndarray
    gun: np.ndarray
    gun_piece: np.ndarray
    self_distance: np.ndarray
    self_pair: np.ndarray
    bodies: tuple[str, ...]
    pieces: tuple[str, ...]

    def nearest(self, i: int) -> str:
        """Sample ``i``'s nearest link and workpiece mesh, for messages."""
        b, p = int(self.arm_body[i]), int(self.arm_piece[i])
        if b < 0:
            return "nothing"
        return f"{self.bodies[b]} against {self.pieces[p] if p >= 0 else '?'}"


@dataclass(frozen=True)
class GunZones:
    """Where the gun may come closer along a move (the gun rule, issue 15): within ``near`` mm
    (``approach + exempt_radius``) of a weld point the TCP may bring the gun as close as
    contact (:data:`weldpath.environment.rules.TOUCH`), measured to the workpiece with the
    ball of ``exempt`` mm round that weld cut out (the tips close on the sheet there);
    elsewhere the gun keeps ``gun_clearance``. ``tool``: the TCP in the flange frame (4 x 4),
    ``welds``: (k, 3) weld points in the part frame.

    Simplification (documented in docs/robot-arm.md): near a weld the whole gun, not only its
    tips, is measured against the cut workpiece; the exempt ball is at most 25 mm and the gun
    stage proves the gun's structure clear of it along its own TCP path."""

    tool: np.ndarray
    welds: np.ndarray
    near: float
    exempt: float

    def __post_init__(self) -> None:
        t = np.array(self.tool, dtype=np.float64)
        w = np.array(self.welds, dtype=np.float64).reshape(-1, 3)
        if t.shape != (4, 4):
            raise ParameterError("gun zones: tool must be a 4 x 4 transform")
        if not (self.near >= 0 and self.exempt >= 0):
            raise ParameterError("gun zones: near and exempt must be >= 0 mm")
        object.__setattr__(self, "tool", t)
        object.__setattr__(self, "welds", w)


@dataclass(frozen=True)
class SegmentVerdict:
    """The verdict on a joint-space segment.

    Attributes
    ----------
    clear
        Proven clear, samples and between them.
    index
        The first failing uniform sample (0 .. ``samples``), or, for a stretch between
        samples that could not be proven, the sample it starts at; -1 when clear.
    fraction
        Where along the segment (0 at ``q0``, 1 at ``q1``) it fails; ``nan`` when clear.
    least
        Least ``distance - need`` over the evaluated samples, mm (< 0 at a failing sample):
        exact where a body comes within ``need`` + one step's displacement + 10 mm, else
        counted as that (segments use coal's fast collision queries as lower bounds).
    what
        What fails (``"link_3 against part.stl"``, ``"link_1 / gun"``, ...); ``""`` when
        clear.
    samples
        Number of uniform steps (``samples + 1`` samples including both ends).
    evaluations
        Samples evaluated, the bisection's included.
    """

    clear: bool
    index: int
    fraction: float
    least: float
    what: str
    samples: int
    evaluations: int


def displacement_bounds(
    model: RobotModel, chain: Sequence[int], vertices: Sequence[np.ndarray]
) -> np.ndarray:
    """(B, 6) ``R[b, j]``: an upper bound, for every configuration, on the distance of any
    vertex of body ``b`` from joint ``j``'s axis (0 for joints after the body's frame).

    Body ``b`` rides rigidly on joint frame ``c = chain[b]`` (-1: the base link), its
    ``vertices[b]`` (n, 3) given in that frame. For ``j == c`` the distance from axis ``c``
    is the same in every configuration (the body turns about it). For ``j < c`` the triangle
    inequality along the chain gives ``dist(p, axis j) <= dist(o_{j+1}, axis j) +
    sum_{k=j+1}^{c-1} |o_{k+1} - o_k| + max |p - o_c|`` with ``o_k`` the origin of joint frame
    ``k`` (on axis ``k``): each term is constant, ``o_{j+1}`` keeping its distance from axis
    ``j`` as the frame turns about it."""
    off = [np.asarray(model.origins[k][:3, 3]) for k in range(N_AXES)]
    link_len = [float(np.linalg.norm(off[k])) for k in range(N_AXES)]
    out = np.zeros((len(chain), N_AXES))
    for b, (c, v) in enumerate(zip(chain, vertices)):
        if c < 0 or len(v) == 0:
            continue
        v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
        a = model.axes[c]
        out[b, c] = float(np.linalg.norm(v - np.outer(v @ a, a), axis=1).max())
        rho = float(np.linalg.norm(v, axis=1).max())
        for j in range(c):
            aj = model.axes[j]
            o = off[j + 1]
            first = float(np.linalg.norm(o - (o @ aj) * aj))
            out[b, j] = first + sum(link_len[k + 1] for k in range(j + 1, c)) + rho
    return out


def torch_vertices(tool: np.ndarray, radius: float, taper: float) -> np.ndarray:
    """(n, 3) vertices, in the flange frame, of the point torch's solid: round (``radius``
    mm, circumscribed by a :data:`TORCH_SIDES`-gon, so the solid holds the round body) from
    the flange's origin along the straight line to the TCP (``tool`` (4 x 4), the TCP in the
    flange frame), narrowing over the last ``taper`` mm to a point at the TCP (the nozzle and
    contact tip). Its convex hull is the body; empty for a zero radius or a TCP on the
    flange."""
    tcp = np.asarray(tool, dtype=np.float64)[:3, 3]
    length = float(np.linalg.norm(tcp))
    if radius <= 0 or length <= 0:
        return np.zeros((0, 3))
    u = tcp / length
    e1 = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    a = 2 * np.pi * np.arange(TORCH_SIDES) / TORCH_SIDES
    ring = (
        radius
        / math.cos(math.pi / TORCH_SIDES)
        * (np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2)
    )
    neck = length - taper
    if neck > 0:
        rings = [ring, ring + neck * u]
    else:  # shorter than its taper: the cone alone, narrower at the flange
        rings = [ring * (length / taper)]
    return np.vstack([*rings, tcp[None]])


def _tf(coal: Any, t: np.ndarray) -> Any:
    return coal.Transform3s(np.ascontiguousarray(t[:3, :3]), np.ascontiguousarray(t[:3, 3]))


def convex_pieces(mesh: Any) -> list[np.ndarray]:
    """The vertices (n, 3) of the convex hulls of a mesh's connected pieces: the solid
    geometry a link is checked as (module docstring)."""
    parts = mesh.split(only_watertight=False) if len(mesh.faces) else []
    out = []
    for part in parts or [mesh]:
        v = np.unique(np.asarray(part.vertices, dtype=np.float64), axis=0)
        if len(v) >= 4:
            out.append(v)
    return out


def _convex(coal: Any, vertices: np.ndarray) -> Any:
    pts = coal.StdVec_Vec3s()
    for v in vertices:
        pts.append(np.ascontiguousarray(v, dtype=np.float64))
    return coal.Convex.convexHull(pts, False, "")


def _link_geometry(
    coal: Any, model: RobotModel, meshes: dict[str, Any]
) -> tuple[list[tuple[Any, ...]], list[np.ndarray], list[str]]:
    """Per body of the chain (base link, six links): its coal convex pieces, their vertices,
    and the links without collision geometry."""
    geometry: list[tuple[Any, ...]] = []
    verts: list[np.ndarray] = []
    missing = []
    for name in (model.base_link, *model.links):
        m = meshes.get(name)
        pieces = convex_pieces(m) if m is not None else []
        if not pieces:
            missing.append(name)
        geometry.append(tuple(_convex(coal, v) for v in pieces))
        verts.append(np.concatenate(pieces) if pieces else np.zeros((0, 3)))
    return geometry, verts, missing


#: The links' geometry read from URDFs, by :func:`weldpath.inputs.robot.collision_key` (the
#: files and their stamps): a placement search builds a scene per base it tries, and the check
#: builds its own, each from the same files. A few robots at a time.
_LINKS: dict[tuple[Any, ...], tuple[list[tuple[Any, ...]], list[np.ndarray], list[str]]] = {}
_LINKS_KEPT = 4


def _urdf_link_geometry(
    model: RobotModel,
) -> tuple[list[tuple[Any, ...]], list[np.ndarray], list[str]]:
    """:func:`_link_geometry` of the URDF's collision meshes, kept while its files are
    unchanged (the coal shapes are only read by queries; the vertex arrays are read-only)."""
    from weldpath.inputs.robot import collision_key, collision_meshes

    key = collision_key(model)
    kept = _LINKS.get(key)
    if kept is None:
        kept = _link_geometry(require_coal(), model, collision_meshes(model))
        for v in kept[1]:
            v.setflags(write=False)
        if len(_LINKS) >= _LINKS_KEPT:
            _LINKS.pop(next(iter(_LINKS)))
        _LINKS[key] = kept
    geometry, verts, missing = kept
    return list(geometry), list(verts), list(missing)


@dataclass(eq=False)
class ArmScene:
    """The arm's bodies against one workpiece (module docstring); build with :meth:`build`.

    ``bodies``: names (base link, six links, and ``gun`` when there is one); ``geometry[b]``
    the body's coal geometries in its frame (the links' convex pieces, the gun's mesh BVH;
    empty: no geometry, not checked); ``chain[b]`` the joint frame it rides on (-1: the base
    link); ``mount[b]`` its frame in that joint frame; ``pairs`` (P, 2) the checked self
    pairs; ``excluded`` the excluded ones; ``reach`` (B, 6) :func:`displacement_bounds`.
    """

    model: RobotModel
    base: np.ndarray
    params: ArmCollisionParams
    collider: Collider
    bodies: tuple[str, ...]
    geometry: tuple[tuple[Any, ...], ...]
    chain: tuple[int, ...]
    mount: np.ndarray
    vertices: tuple[np.ndarray, ...]  #: every body's vertices in its own frame
    pairs: np.ndarray
    excluded: frozenset[tuple[int, int]]
    reach: np.ndarray
    gun: int  #: index of the tool body (the gun, or the point torch's solid), -1 without one
    gun_set: TriangleSet | None = None  #: the gun's triangles (its mesh frame moved to the body)
    torch: bool = False  #: the tool body is the point torch (:func:`torch_vertices`)
    torch_tool: np.ndarray | None = None  #: the torch's TCP in the flange frame
    _locals: dict[tuple[float, ...], Collider] = field(default_factory=dict, repr=False)
    _reach_cache: dict[tuple[float, ...], float] = field(default_factory=dict, repr=False)

    # -- building ----------------------------------------------------------------------------

    @classmethod
    def build(
        cls,
        model: RobotModel,
        base: np.ndarray,
        workpiece: Any,
        gun_triangles: np.ndarray | None = None,
        gun_mount: np.ndarray | None = None,
        params: ArmCollisionParams | None = None,
        *,
        meshes: dict[str, Any] | None = None,
        rng: np.random.Generator | None = None,
        torch_tool: np.ndarray | None = None,
    ) -> ArmScene:
        """The scene of ``model`` standing at ``base`` (4 x 4, base link in the part frame).

        ``workpiece``: the part's triangles (m, 3, 3) mm, or a coal
        :class:`~weldpath.environment.collision.Collider` (or anything with a ``collider``,
        the gun stage's :class:`~weldpath.environment.gun_access.GunScene`), reused as is.
        ``gun_triangles``: the gun mesh in its own frame (open), mounted by ``gun_mount``
        (the gun mesh's frame in the flange frame); ``None``: no gun (the point torch).
        ``torch_tool``: without a gun, the TCP in the flange frame: the point torch becomes
        a solid body (:func:`torch_vertices`, ``params.torch_radius``) in the gun's place,
        the *tool body*, under the torch's rule (docs/robot-arm.md "Arm collisions").
        ``meshes``: the links' collision meshes, name -> trimesh in the link frame, mm
        (default read from the URDF). ``rng``: the joint vectors the excluded pairs are
        found from (default ``default_rng(0)``, so a scene is the same every time)."""
        coal = require_coal()
        p = params or ArmCollisionParams()
        collider = _as_collider(workpiece)
        if meshes is None:
            geometry, verts, missing = _urdf_link_geometry(model)
        else:
            geometry, verts, missing = _link_geometry(coal, model, meshes)
        names = [model.base_link, *model.links]
        chain = [-1, *range(N_AXES)]
        mounts = [np.eye(4) for _ in names]
        if missing:
            log.warning(
                "robot %s: no collision geometry for %s: not checked for collisions",
                model.name,
                ", ".join(missing),
            )
        gun = -1
        gun_set = None
        if gun_triangles is not None and len(gun_triangles):
            if gun_mount is None:
                raise ParameterError("a gun mesh needs its gun_mount (gun frame in the flange)")
            gun = len(names)
            names.append(GUN)
            chain.append(N_AXES - 1)
            mounts.append(np.asarray(model.tip) @ np.asarray(gun_mount, dtype=np.float64))
            tri = np.asarray(gun_triangles, dtype=np.float64).reshape(-1, 3, 3)
            gun_set = TriangleSet(tri, np.zeros(len(tri), np.int32), (GUN,))
            geometry.append((gun_set.bvh,))
            verts.append(tri.reshape(-1, 3))
        torch = False
        if gun < 0 and torch_tool is not None:
            tv = torch_vertices(torch_tool, p.torch_radius, p.torch_taper)
            if len(tv):
                gun, torch = len(names), True
                names.append(TORCH)
                chain.append(N_AXES - 1)
                mounts.append(np.asarray(model.tip, dtype=np.float64))
                geometry.append((_convex(coal, tv),))
                verts.append(tv)
        mount = np.array(mounts)
        in_frame = [v @ mount[b][:3, :3].T + mount[b][:3, 3] for b, v in enumerate(verts)]
        scene = cls(
            model=model,
            base=np.array(base, dtype=np.float64),
            params=p,
            collider=collider,
            bodies=tuple(names),
            geometry=tuple(geometry),
            chain=tuple(chain),
            mount=mount,
            vertices=tuple(verts),
            pairs=np.zeros((0, 2), dtype=int),
            excluded=frozenset(),
            reach=displacement_bounds(model, chain, in_frame),
            gun=gun,
            gun_set=gun_set,
            torch=torch,
            torch_tool=None if not torch else np.array(torch_tool, dtype=np.float64),
        )
        scene._set_pairs(rng if rng is not None else np.random.default_rng(0))
        return scene

    def _set_pairs(self, rng: np.random.Generator) -> None:
        """The checked self pairs: all pairs of bodies with geometry but the excluded ones
        (adjacent in the chain, or in contact at every sampled joint vector)."""
        have = [b for b, g in enumerate(self.geometry) if g]
        candidates = []
        excluded = set()
        for u, v in itertools.combinations(have, 2):
            cu, cv = self.chain[u], self.chain[v]
            if cu == cv or (abs(cu - cv) <= NEAR_LINKS and self.gun not in (u, v)):
                excluded.add((u, v))  # neighbours in the chain (and the gun on link 6)
            else:
                candidates.append((u, v))
        lo, hi = self.model.lower, self.model.upper
        q = lo + (hi - lo) * rng.random((self.params.acm_samples, N_AXES))
        zero = self._poses(np.clip(np.zeros(N_AXES), lo, hi))[0]
        poses = self._poses(q)
        need = math.ceil(ACM_FRACTION * len(q))
        for u, v in candidates:
            if self._pair_hit(u, v, zero, 0.0):
                excluded.add((u, v))  # touching in the model's own reference pose
                continue
            hits = 0
            for i in range(len(q)):
                hits += self._pair_hit(u, v, poses[i], 0.0)
                if hits >= need or hits + len(q) - 1 - i < need:
                    break
            if hits >= need:
                excluded.add((u, v))  # touching (almost) everywhere
        self.excluded = frozenset(excluded)
        self.pairs = np.array(
            [(u, v) for u, v in candidates if (u, v) not in excluded], dtype=int
        ).reshape(-1, 2)
        log.debug(
            "arm scene %s: %d self pairs checked, excluded %s",
            self.model.name,
            len(self.pairs),
            sorted((self.bodies[u], self.bodies[v]) for u, v in excluded),
        )

    # -- poses and elementary queries ---------------------------------------------------------

    def _poses(self, q: np.ndarray) -> np.ndarray:
        """(N, B, 4, 4) every body's frame in the part frame."""
        q = np.asarray(q, dtype=np.float64).reshape(-1, N_AXES)
        frames = self.model.joint_frames(q)  # (N, 7, 4, 4)
        out = np.empty((len(q), len(self.bodies), 4, 4))
        for b, c in enumerate(self.chain):
            if c < 0:
                out[:, b] = self.base @ self.mount[b]
            else:
                out[:, b] = self.base @ frames[:, c] @ self.mount[b]
        return out

    @functools.cached_property
    def spheres(self) -> tuple[np.ndarray, np.ndarray]:
        """(B, 3) centres (in each body's frame) and (B,) radii of spheres holding every
        body's geometry (its vertices' box centre; radius 0 for a body without geometry)."""
        c = np.zeros((len(self.bodies), 3))
        r = np.zeros(len(self.bodies))
        for b, v in enumerate(self.vertices):
            if len(v):
                c[b] = (v.min(axis=0) + v.max(axis=0)) / 2.0
                r[b] = float(np.linalg.norm(v - c[b], axis=1).max())
        return c, r

    def pair_gaps(self, poses: np.ndarray) -> np.ndarray:
        """(N, P) a lower bound on the distance of each checked pair at the samples' body
        ``poses`` (N, B, 4, 4): the distance of their bounding spheres (:attr:`spheres`),
        which no two points of the bodies can be closer than (a broad phase: a pair whose
        gap exceeds a margin needs no coal query)."""
        if not len(self.pairs):
            return np.zeros((len(poses), 0))
        c, r = self.spheres
        u, v = self.pairs[:, 0], self.pairs[:, 1]
        pu, pv = poses[:, u], poses[:, v]  # (N, P, 4, 4)
        cu = np.einsum("npij,pj->npi", pu[..., :3, :3], c[u]) + pu[..., :3, 3]
        cv = np.einsum("npij,pj->npi", pv[..., :3, :3], c[v]) + pv[..., :3, 3]
        return np.asarray(np.linalg.norm(cu - cv, axis=2) - (r[u] + r[v]))

    @property
    def arm_bodies(self) -> list[int]:
        """The links with geometry (every body but the gun)."""
        return [b for b, g in enumerate(self.geometry) if g and b != self.gun]

    def _part_distance(
        self, b: int, poses: np.ndarray, fixed: Collider | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(N,) distance of body ``b`` at its ``poses`` (N, 4, 4) to the part (negative:
        penetration of a convex piece), and the nearest workpiece triangle."""
        coal = require_coal()
        col = fixed or self.collider
        n = len(poses)
        d = np.full(n, np.inf)
        tri = np.full(n, -1, dtype=np.int64)
        if col.fixed.empty or not self.geometry[b]:
            return d, tri
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        ident = coal.Transform3s()
        for i in range(n):
            tf = _tf(coal, poses[i])
            for g in self.geometry[b]:
                res.clear()
                x = coal.distance(g, tf, col.fixed.bvh, ident, req, res)
                if b == self.gun and not self.torch:  # the gun is a mesh: 0 on contact
                    x = max(0.0, x)
                if x < d[i]:
                    d[i], tri[i] = x, res.b2
                    if res.b2 < 0:  # (a penetrating query may not name the triangle)
                        tri[i] = _contact_triangle(coal, g, tf, col.fixed.bvh, ident)
        return d, tri

    def _part_hit(
        self, b: int, poses: np.ndarray, margin: float, local: Collider | None = None
    ) -> np.ndarray:
        """(N,) body ``b`` closer than ``margin`` to the part (or to ``local``; touching at
        0)."""
        coal = require_coal()
        col = local or self.collider
        n = len(poses)
        hit = np.zeros(n, dtype=bool)
        if col.fixed.empty or not self.geometry[b]:
            return hit
        req, res = coal.CollisionRequest(), coal.CollisionResult()
        req.security_margin = float(margin)
        ident = coal.Transform3s()
        fixed = col.fixed.bvh
        for i in range(n):
            tf = _tf(coal, poses[i])
            for g in self.geometry[b]:
                res.clear()
                if coal.collide(g, tf, fixed, ident, req, res):
                    hit[i] = True
                    break
        return hit

    def _pair_distance(self, u: int, v: int, pose: np.ndarray) -> float:
        """Distance between bodies ``u`` and ``v`` at one sample's poses (B, 4, 4)."""
        coal = require_coal()
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        tu, tv = _tf(coal, pose[u]), _tf(coal, pose[v])
        best = math.inf
        for gu in self.geometry[u]:
            for gv in self.geometry[v]:
                res.clear()
                best = min(best, coal.distance(gu, tu, gv, tv, req, res))
        return best

    def _pair_hit(self, u: int, v: int, pose: np.ndarray, margin: float) -> bool:
        coal = require_coal()
        req, res = coal.CollisionRequest(), coal.CollisionResult()
        req.security_margin = float(margin)
        tu, tv = _tf(coal, pose[u]), _tf(coal, pose[v])
        for gu in self.geometry[u]:
            for gv in self.geometry[v]:
                res.clear()
                if coal.collide(gu, tu, gv, tv, req, res):
                    return True
        return False

    def _part_lower(
        self, b: int, poses: np.ndarray, margin: np.ndarray, fixed: Collider | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(N,) a lower bound on body ``b``'s distance to the part: ``margin[i]`` where coal's
        collision query with that security margin finds nothing closer (fast), else the exact
        distance (:meth:`_part_distance`); and the nearest triangle (-1 where not exact)."""
        coal = require_coal()
        col = fixed or self.collider
        n = len(poses)
        out = np.full(n, np.inf)
        tri = np.full(n, -1, dtype=np.int64)
        if col.fixed.empty or not self.geometry[b]:
            return out, tri
        req, res = coal.CollisionRequest(), coal.CollisionResult()
        ident = coal.Transform3s()
        near = []
        for i in range(n):
            req.security_margin = float(margin[i])
            tf = _tf(coal, poses[i])
            hit = False
            for g in self.geometry[b]:
                res.clear()
                if coal.collide(g, tf, col.fixed.bvh, ident, req, res):
                    hit = True
                    break
            if hit:
                near.append(i)
            else:
                out[i] = margin[i]
        if near:
            out[near], tri[near] = self._part_distance(b, poses[near], col)
        return out, tri

    def _pair_lower(self, u: int, v: int, pose: np.ndarray, margin: float) -> float:
        """A lower bound on the distance of bodies ``u``, ``v``: ``margin`` when nothing is
        closer, else the exact distance."""
        if not self._pair_hit(u, v, pose, margin):
            return margin
        return self._pair_distance(u, v, pose)

    # -- queries -----------------------------------------------------------------------------

    def distances(
        self,
        q: np.ndarray,
        within: float | None = None,
        *,
        links: bool = True,
        pairs: bool = True,
        gun: bool = True,
    ) -> ArmDistances:
        """Distances at joint vectors ``q`` (N, 6) rad (:class:`ArmDistances`), exact; with
        ``within`` (mm) exact only below it and reported as ``within`` elsewhere (a lower
        bound: coal's collision query with that security margin finds nothing closer, which
        is much faster than a distance far from the part; the nearest body and piece are then
        -1). ``links``, ``pairs``, ``gun`` ``False``: that part is not measured (``inf``)."""
        q = np.asarray(q, dtype=np.float64).reshape(-1, N_AXES)
        n = len(q)
        poses = self._poses(q)
        arm = np.full(n, np.inf)
        body = np.full(n, -1)
        piece = np.full(n, -1)
        for b in self.arm_bodies if links else []:
            d, ft = self._measure(b, poses[:, b], within)
            better = d < arm
            exact = d[better] < within if within is not None else True
            arm[better], body[better] = d[better], np.where(exact, b, -1)
            piece[better] = self._piece(ft[better])
        gun_d = np.full(n, np.inf)
        gun_piece = np.full(n, -1)
        if self.gun >= 0 and gun:
            gun_d, ft = self._measure(self.gun, poses[:, self.gun], within)
            gun_piece = self._piece(ft)
        self_d = np.full(n, np.inf)
        pair = np.full((n, 2), -1)
        checked = self.pairs if pairs else self.pairs[:0]
        # (with ``within``: pairs whose bounding spheres are that far apart need no query)
        far = self.pair_gaps(poses) >= within if within is not None and len(checked) else None
        for k, (u, v) in enumerate(checked):
            for i in range(n):
                if within is None:
                    x = self._pair_distance(u, v, poses[i])
                elif far is not None and far[i, k]:
                    x = float(within)
                else:
                    x = self._pair_lower(u, v, poses[i], within)
                if x < self_d[i]:
                    self_d[i] = x
                    pair[i] = (u, v) if within is None or x < within else (-1, -1)
        return ArmDistances(
            arm, body, piece, gun_d, gun_piece, self_d, pair, self.bodies, self.collider.fixed.names
        )

    def _measure(
        self, b: int, poses: np.ndarray, within: float | None, fixed: Collider | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        if within is None:
            return self._part_distance(b, poses, fixed)
        return self._part_lower(b, poses, np.full(len(poses), float(within)), fixed)

    def gun_distances(
        self, q: np.ndarray, fixed: Collider | None = None, within: float | None = None
    ) -> np.ndarray:
        """(N,) the gun's distance to the part (or to ``fixed``, e.g. :meth:`local_collider`:
        the part with a weld's exempt ball cut out) at joint vectors ``q``, exact (below
        ``within`` when given, as :meth:`distances`); ``inf`` without a gun."""
        q = np.asarray(q, dtype=np.float64).reshape(-1, N_AXES)
        if self.gun < 0:
            return np.full(len(q), np.inf)
        return self._measure(self.gun, self._poses(q)[:, self.gun], within, fixed)[0]

    def _piece(self, triangles: np.ndarray) -> np.ndarray:
        lab = self.collider.fixed.label
        t = np.asarray(triangles, dtype=np.int64)
        if not len(lab):
            return np.full(len(t), -1)
        return np.where(t >= 0, lab[np.maximum(t, 0)], -1).astype(int)

    def clear(self, q: np.ndarray, gun_exempt: bool = False) -> np.ndarray:
        """(N,) whether each joint vector keeps the arm rule
        (:func:`weldpath.environment.rules.arm_needs`): the links ``arm_clearance`` from the
        part, the checked pairs ``self_clearance`` apart, and the gun, unless ``gun_exempt``
        (at a weld pose, which the gun stage proved under the gun rule), ``gun_clearance``
        from the part. The point torch's body keeps ``torch_clearance``; with ``gun_exempt``
        (at a weld pose: its tip is on the weld) it must not touch the part with the
        ``torch_exempt`` ball round its TCP cut out. Coal's collision queries with a
        security margin (faster than distances); samples that fail are not queried
        further."""
        q = np.asarray(q, dtype=np.float64).reshape(-1, N_AXES)
        poses = self._poses(q)
        arm_need, self_need = rules.arm_needs(self.params.arm_clearance, self.params.self_clearance)
        ok = np.ones(len(q), dtype=bool)
        if self.torch and gun_exempt:  # the torch at its weld: against the part, tip cut out
            ok &= ~self.torch_hits_at_weld(q, poses)
        # the bodies nearest the tool first: at weld poses they are the ones that hit
        checks = [(b, arm_need) for b in reversed(self.arm_bodies)]
        if self.gun >= 0 and not gun_exempt:
            checks.insert(0, (self.gun, self.tool_away()))
        for b, need in checks:
            idx = np.flatnonzero(ok)
            if not len(idx):
                break
            ok[idx[self._part_hit(b, poses[idx, b], need)]] = False
        for u, v in self.pairs:
            for i in np.flatnonzero(ok):
                if self._pair_hit(u, v, poses[i], self_need):
                    ok[i] = False
        return ok

    def tool_away(self) -> float:
        """What the tool body keeps from the part away from the welds, mm: the gun's
        ``gun_clearance`` or the torch's ``torch_clearance``, never less than touching."""
        if self.torch:
            return max(self.params.torch_clearance, rules.TOUCH)
        return _gun_away(self.params.gun_clearance)

    def tool_exempt(self, gun_exempt_radius: float) -> float:
        """The exempt ball round a weld for the tool body: the gun's ``exempt_radius`` (given)
        or the torch's ``torch_exempt``."""
        return self.params.torch_exempt if self.torch else float(gun_exempt_radius)

    def torch_hits_at_weld(self, q: np.ndarray, poses: np.ndarray | None = None) -> np.ndarray:
        """(N,) the torch at weld poses ``q`` touches the part with the ``torch_exempt`` ball
        round its TCP (the weld) cut out (all ``False`` without the torch)."""
        q = np.asarray(q, dtype=np.float64).reshape(-1, N_AXES)
        if not self.torch or self.torch_tool is None:
            return np.zeros(len(q), dtype=bool)
        poses = self._poses(q) if poses is None else poses
        tcp = (self.base @ self.model.fk(q) @ self.torch_tool)[:, :3, 3]
        radius = _round_up(self.gun_reach(self.torch_tool) + rules.TOUCH + 1.0)
        hit = np.zeros(len(q), dtype=bool)
        for i, t in enumerate(np.round(tcp, 6)):
            local = self.local_collider(t, self.params.torch_exempt, radius)
            pose = poses[i : i + 1, self.gun]
            hit[i] = bool(self._part_hit(self.gun, pose, rules.TOUCH, local)[0])
        return hit

    # -- segments ----------------------------------------------------------------------------

    def local_collider(self, weld: np.ndarray, exempt: float, radius: float) -> Collider:
        """The workpiece's triangles within ``radius`` mm of ``weld`` with the ball of
        ``exempt`` mm round it cut out (cached per weld, exempt ball and radius).

        Distances to it stand for distances to the cut workpiece as long as the body lies
        within ``radius - M`` of the weld and only distances below M matter (a left-out
        triangle is farther than M from every point of the body): with the TCP within
        ``near`` of the weld, ``radius = near + gun_reach(tool) + M`` (:meth:`gun_reach`)."""
        key = (
            *np.round(np.asarray(weld, dtype=np.float64), 9).tolist(),
            float(exempt),
            float(radius),
        )
        if key not in self._locals:
            self._locals[key] = self.collider.local(np.asarray(weld, float), radius, exempt)
        return self._locals[key]

    def gun_reach(self, tool: np.ndarray) -> float:
        """Largest distance of a gun point from the TCP (``tool``, in the flange frame), mm;
        0 without a gun (cached per tool)."""
        if self.gun < 0:
            return 0.0
        key = tuple(np.asarray(tool, dtype=np.float64).ravel().tolist())
        if key not in self._reach_cache:
            self._reach_cache[key] = self._gun_reach(tool)
        return self._reach_cache[key]

    def _gun_reach(self, tool: np.ndarray) -> float:
        m = self.mount[self.gun]
        v = self.vertices[self.gun] @ m[:3, :3].T + m[:3, 3]  # in the last joint frame
        tcp = (np.asarray(self.model.tip) @ np.asarray(tool, dtype=np.float64))[:3, 3]
        return float(np.linalg.norm(v - tcp, axis=1).max())

    def tcp_bounds(self, tool: np.ndarray) -> np.ndarray:
        """(6,) the displacement bound of the TCP point (``tool`` in the flange frame)."""
        p = (np.asarray(self.model.tip) @ np.asarray(tool, dtype=np.float64))[:3, 3]
        return displacement_bounds(self.model, [N_AXES - 1], [p[None]])[0]

    def segment_clear(
        self,
        q0: np.ndarray,
        q1: np.ndarray,
        gun_exempt: bool = False,
        zones: GunZones | None = None,
    ) -> SegmentVerdict:
        """Prove the joint-space segment ``q0 -> q1`` (rad, linear in joint space) clear
        under the arm rule, and under the gun rule for the gun unless ``gun_exempt``:
        ``gun_clearance`` everywhere, or with ``zones`` contact allowed near the welds
        (:class:`GunZones`). Sampled at most ``max_step_deg`` per axis apart; between two
        samples every constraint must satisfy
        :func:`weldpath.environment.rules.advancement_clear` with the bodies'
        :func:`displacement_bounds`, else the stretch is halved (down to
        :data:`MIN_STRETCH` mm)."""
        a = np.asarray(q0, dtype=np.float64).reshape(N_AXES)
        b = np.asarray(q1, dtype=np.float64).reshape(N_AXES)
        delta = b - a
        n = max(1, math.ceil(float(np.abs(delta).max()) / math.radians(self.params.max_step_deg)))
        ev = _SegmentEvaluator(self, a, delta, gun_exempt, zones)
        ss = np.linspace(0.0, 1.0, n + 1)
        start = 0
        last: _Values | None = None
        while start < n + 1:  # in chunks, so a collision early on stops the work early
            stop = min(n + 1, start + _CHUNK)
            lo = max(0, start - 1)
            values = ev.evaluate(ss[start:stop])
            if last is not None:
                values = _Values.stack(last, values)
            bad = np.flatnonzero(values.slack.min(axis=1) < 0)
            if len(bad):
                i = lo + int(bad[0])
                k = int(bad[0])
                return SegmentVerdict(
                    False, i, float(ss[i]), ev.least, ev.describe(values, k), n, ev.count
                )
            for i in range(len(values.zone) - 1):
                fault = ev.prove(ss[lo + i], ss[lo + i + 1], values.row(i), values.row(i + 1))
                if fault is not None:
                    s, what = fault
                    return SegmentVerdict(False, lo + i, s, ev.least, what, n, ev.count)
            last = values.row(len(values.zone) - 1)
            start = stop
        return SegmentVerdict(True, -1, math.nan, ev.least, "", n, ev.count)


def _gun_away(gun_clearance: float) -> float:
    """What the gun keeps away from the welds (the gun rule along a move, not near a weld),
    never less than touching."""
    return max(rules.gun_move_needs(gun_clearance, near_weld=False)[0], rules.TOUCH)


def _round_up(radius: float, step: float = 100.0) -> float:
    """``radius`` rounded up to whole ``step`` mm (fewer cached local colliders)."""
    return step * math.ceil(radius / step)


def _contact_triangle(coal: Any, g: Any, tf: Any, bvh: Any, ident: Any) -> int:
    """The workpiece triangle of the first contact of ``g`` at ``tf`` (-1: none)."""
    req, res = coal.CollisionRequest(), coal.CollisionResult()
    req.num_max_contacts = 1
    if coal.collide(g, tf, bvh, ident, req, res) and res.numContacts():
        return int(res.getContact(0).b2)
    return -1


def _as_collider(workpiece: Any) -> Collider:
    if isinstance(workpiece, Collider):
        return workpiece
    if hasattr(workpiece, "collider") and isinstance(workpiece.collider, Collider):
        return workpiece.collider
    tri = np.asarray(workpiece, dtype=np.float64).reshape(-1, 3, 3)
    return Collider.of_workpiece(tri, None, ["workpiece"])


@dataclass
class _Values:
    """Per sample (rows) and constraint (columns): distance, need, slack; the TCP's zone
    (-1: none) and the gun's distance to the full workpiece (for stretches across zones)."""

    distance: np.ndarray
    need: np.ndarray
    zone: np.ndarray
    gun_full: np.ndarray

    @property
    def slack(self) -> np.ndarray:
        return self.distance - self.need

    @staticmethod
    def stack(a: _Values, b: _Values) -> _Values:
        return _Values(
            np.vstack([a.distance, b.distance]),
            np.vstack([a.need, b.need]),
            np.concatenate([a.zone, b.zone]),
            np.concatenate([a.gun_full, b.gun_full]),
        )

    def row(self, i: int) -> _Values:
        return _Values(
            self.distance[i : i + 1],
            self.need[i : i + 1],
            self.zone[i : i + 1],
            self.gun_full[i : i + 1],
        )


class _SegmentEvaluator:
    """Constraint values along one segment: columns are the links against the part, then
    the checked self pairs, then the gun against the part (unless exempt)."""

    def __init__(
        self,
        scene: ArmScene,
        a: np.ndarray,
        delta: np.ndarray,
        gun_exempt: bool,
        zones: GunZones | None,
    ) -> None:
        self.scene, self.a, self.delta, self.zones = scene, a, delta, zones
        p = scene.params
        self.arm_need, self.self_need = rules.arm_needs(p.arm_clearance, p.self_clearance)
        self.links = scene.arm_bodies
        self.with_gun = scene.gun >= 0 and not gun_exempt
        ad = np.abs(delta)
        # displacement over the whole segment: links against the part (absolute) ...
        disp = [float(scene.reach[b] @ ad) for b in self.links]
        # ... pairs: the deeper body relative to the other (joints between them only)
        for u, v in scene.pairs:
            cu, cv = scene.chain[u], scene.chain[v]
            deep = u if cu > cv else v
            lo, hi = min(cu, cv), max(cu, cv)
            mask = np.zeros(N_AXES)
            mask[lo + 1 : hi + 1] = 1.0
            disp.append(float(scene.reach[deep] @ (ad * mask)))
        if self.with_gun:
            disp.append(float(scene.reach[scene.gun] @ ad))
        self.disp = np.array(disp)  # per constraint, over the whole segment (s in [0, 1])
        # a body farther than need + one step's displacement needs no exact distance
        n = max(1, math.ceil(float(ad.max()) / math.radians(p.max_step_deg)))
        self.step = self.disp / n + _LOOK
        self.tcp_disp = (
            float(scene.tcp_bounds(zones.tool) @ ad) if zones is not None and self.with_gun else 0.0
        )
        self.count = 0
        self.least = math.inf

    def evaluate(self, ss: np.ndarray, only: np.ndarray | None = None) -> _Values:
        """The constraint values at segment parameters ``ss``; with ``only`` (a bool mask of
        the constraints) just those, the others ``inf`` (proven already over the stretch
        being halved: they need no value inside it)."""
        sc = self.scene
        q = self.a + np.asarray(ss)[:, None] * self.delta
        n = len(q)
        self.count += n
        poses = sc._poses(q)
        cols, needs = [], []
        k = 0
        inf = np.full(n, np.inf)

        def wanted(k: int) -> bool:
            return only is None or bool(only[k])

        for b in self.links:
            if wanted(k):
                m_arm = np.full(n, self.arm_need + self.step[k])
                cols.append(sc._part_lower(b, poses[:, b], m_arm)[0])
            else:
                cols.append(inf)
            needs.append(np.full(n, self.arm_need))
            k += 1
        npairs = len(sc.pairs)
        if npairs:
            margins = self.self_need + self.step[k : k + npairs]
            want = np.array([wanted(k + i) for i in range(npairs)])
            # the broad phase: pairs whose bounding spheres are farther apart than the margin
            far = sc.pair_gaps(poses) >= margins if want.any() else None
            for p_i, (u, v) in enumerate(sc.pairs):
                col = np.full(n, np.inf)
                if want[p_i]:
                    assert far is not None
                    mp = float(margins[p_i])
                    col = np.array(
                        [
                            mp if far[t, p_i] else sc._pair_lower(u, v, poses[t], mp)
                            for t in range(n)
                        ]
                    )
                cols.append(col)
                needs.append(np.full(n, self.self_need))
            k += npairs
        zone = np.full(n, -1)
        gun_full = np.full(n, np.inf)
        if self.with_gun and not wanted(k):
            cols.append(inf)
            needs.append(np.zeros(n))
        elif self.with_gun:
            g = sc.gun
            clearance = sc.tool_away()
            gun_d = np.full(n, np.inf)
            need = np.full(n, clearance)
            if self.zones is not None:
                z = self.zones
                tcp = (sc.base @ sc.model.fk(q) @ z.tool)[:, :3, 3]
                if len(z.welds):
                    dw = np.linalg.norm(tcp[:, None, :] - z.welds[None], axis=2)
                    w = np.argmin(dw, axis=1)
                    zone = np.where(dw[np.arange(n), w] <= z.near, w, -1)
                touch = rules.gun_move_needs(sc.params.gun_clearance, near_weld=True)[0]
                m = np.array([touch + self.step[k]])
                radius = _round_up(z.near + sc.gun_reach(z.tool) + float(m[0]) + 1.0)
                for i in np.flatnonzero(zone >= 0):
                    local = sc.local_collider(z.welds[zone[i]], z.exempt, radius)
                    gun_d[i] = sc._part_lower(g, poses[i : i + 1, g], m, local)[0][0]
                    need[i] = touch
            gun_full = sc._part_lower(g, poses[:, g], np.full(n, clearance + self.step[k]))[0]
            cols.append(np.where(zone >= 0, gun_d, gun_full))
            needs.append(need)
        if not cols:
            cols, needs = [np.full(n, np.inf)], [np.zeros(n)]
        v = _Values(np.column_stack(cols), np.column_stack(needs), zone, gun_full)
        self.least = min(self.least, float(v.slack.min()))
        return v

    def describe(self, v: _Values, i: int) -> str:
        k = int(np.argmin(v.slack[i]))
        return self.name_of(k)

    def name_of(self, k: int) -> str:
        sc = self.scene
        nl, npairs = len(self.links), len(sc.pairs)
        if k < nl:
            return f"{sc.bodies[self.links[k]]} against the part"
        if k < nl + npairs:
            u, v = sc.pairs[k - nl]
            return f"{sc.bodies[u]} / {sc.bodies[v]}"
        return f"{sc.bodies[sc.gun]} against the part"

    def _stretch_ok(self, s0: float, s1: float, va: _Values, vb: _Values) -> np.ndarray:
        """Per constraint: proven over ``[s0, s1]`` by conservative advancement."""
        d = self.disp * (s1 - s0)
        da, db = va.distance[0].copy(), vb.distance[0].copy()
        need = np.maximum(va.need[0], vb.need[0])
        if self.with_gun:
            z = self.zones
            za, zb = int(va.zone[0]), int(vb.zone[0])
            clearance = self.scene.tool_away()
            dg = float(d[-1])
            # the stricter rule over the whole stretch, to the full workpiece
            gun_ok = bool(rules.advancement_clear(va.gun_full[0], vb.gun_full[0], dg, clearance))
            if not gun_ok and z is not None and (za >= 0 or zb >= 0):
                sc = self.scene
                qa = self.a + s0 * self.delta
                qb = self.a + s1 * self.delta
                ta = (sc.base @ sc.model.fk(qa) @ z.tool)[:3, 3]
                tb = (sc.base @ sc.model.fk(qb) @ z.tool)[:3, 3]
                tcp = self.tcp_disp * (s1 - s0)
                touch = rules.gun_move_needs(sc.params.gun_clearance, near_weld=True)[0]
                gun_ok = rules.zone_stretch_clear(
                    z.welds,
                    z.near,
                    (ta, tb),
                    tcp,
                    (za, zb),
                    (float(va.distance[0][-1]), float(vb.distance[0][-1])),
                    (float(va.gun_full[0]), float(vb.gun_full[0])),
                    dg,
                    touch,
                    clearance,
                )
            ok = rules.advancement_clear(da, db, d, need)
            ok[-1] = gun_ok
            return ok
        return rules.advancement_clear(da, db, d, need)

    def prove(self, s0: float, s1: float, va: _Values, vb: _Values) -> tuple[float, str] | None:
        """``None`` when ``[s0, s1]`` is proven clear, else (where, what) of the fault."""
        stack = [(s0, s1, va, vb)]
        while stack:
            sa, sb, a, b = stack.pop()
            ok = self._stretch_ok(sa, sb, a, b)
            if ok.all():
                continue
            if float(self.disp.max()) * (sb - sa) <= MIN_STRETCH:
                return (sa + sb) / 2, self.name_of(int(np.flatnonzero(~ok)[0]))
            sm = (sa + sb) / 2
            # only the constraints not proven over [sa, sb] need values inside it
            m = self.evaluate(np.array([sm]), only=~ok if len(ok) == len(self.disp) else None)
            if m.slack.min() < 0:
                return sm, self.name_of(int(np.argmin(m.slack[0])))
            stack += [(sm, sb, m, b), (sa, sm, a, m)]
        return None
