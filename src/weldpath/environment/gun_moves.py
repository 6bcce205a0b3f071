"""Gun-clear moves: a checker for a path of TCP poses that proves the whole gun clear between
its samples, and the choice of the straight approach / retract direction at a weld.

A path is a list of TCP poses ``[x, y, z, qw, qx, qy, qz]`` (part frame), linear in position
and slerp in rotation between entries (the plan file's ``tcp_poses``). :func:`check_tcp_path`
samples it at most :data:`MAX_STEP` mm and :data:`MAX_TURN` degrees apart and, between
consecutive samples, applies conservative advancement: no point of the gun moves farther than
``D = |dp| + r * dtheta`` between two samples (``r``: the gun's largest distance from its TCP,
``dtheta``: the turn in radians), so if the distances ``d_a``, ``d_b`` at the samples satisfy
``(d_a + d_b - D) / 2 >= need``, the gun keeps ``need`` all the way between them; otherwise the
stretch is halved until it does or a sample fails. Nothing slips between samples.

The rule along a move (issue 15): within ``approach + exempt_radius`` of a weld point the gun
may come as close as contact but must not touch, and its tips may touch only inside
``exempt_radius`` of that weld; elsewhere every part keeps ``gun_clearance``. The gun is open
along every move (it closes only at the weld).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from weldpath.environment import rules
from weldpath.environment.collision import Collider, TriangleSet
from weldpath.environment.gun_access import GunAccessParams, GunScene
from weldpath.inputs.gun.model import matrix_of_quaternion, quaternion_of_matrix

__all__ = [
    "MAX_STEP",
    "MAX_TURN",
    "ApproachChoice",
    "PathCheck",
    "PathFault",
    "approach_move",
    "check_closing",
    "check_tcp_path",
    "interpolate",
    "pose_matrix",
    "prove_segment",
    "turn_angle",
]

MAX_STEP = 2.0  #: mm between samples along a path, at most (issue 15)
MAX_TURN = 1.0  #: degrees between samples along a path, at most (issue 15)
#: Shortest stretch conservative advancement halves down to, mm of gun displacement; a
#: stretch that short that still cannot be proved clear is a fault.
MIN_STRETCH = 1e-3


def pose_matrix(row: Sequence[float] | np.ndarray) -> np.ndarray:
    """4x4 pose of ``[x, y, z, qw, qx, qy, qz]``."""
    t = np.eye(4)
    t[:3, :3] = matrix_of_quaternion(np.asarray(row[3:7], dtype=np.float64))
    t[:3, 3] = row[:3]
    return t


def _row(t: np.ndarray) -> np.ndarray:
    return np.concatenate([t[:3, 3], quaternion_of_matrix(t[:3, :3])])


def turn_angle(qa: np.ndarray, qb: np.ndarray) -> float:
    """Rotation angle between unit quaternions, radians."""
    return 2.0 * math.acos(min(1.0, abs(float(qa @ qb))))


def interpolate(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """The path between rows ``a`` and ``b`` at fraction ``s``: linear position, slerp."""
    qa, qb = a[3:7] / np.linalg.norm(a[3:7]), b[3:7] / np.linalg.norm(b[3:7])
    if float(qa @ qb) < 0:  # the short way round
        qb = -qb
    dot = min(1.0, float(qa @ qb))
    theta = math.acos(dot)
    if theta < 1e-12:
        q = qa
    else:
        q = (math.sin((1 - s) * theta) * qa + math.sin(s * theta) * qb) / math.sin(theta)
    q = q / np.linalg.norm(q)
    return np.concatenate([a[:3] + s * (b[:3] - a[:3]), -q if q[0] < 0 else q])


@dataclass(frozen=True)
class PathFault:
    """Where a path is not clear: entry ``segment`` (from entry ``segment`` to the next) at
    fraction ``s``, the distance found, what was needed there, and the gun part and workpiece
    mesh nearest."""

    segment: int
    s: float
    distance: float
    need: float
    part: str
    obstacle: str


@dataclass(frozen=True)
class PathCheck:
    """The verdict on a path: ``ok``, the faults (the first per segment), the number of
    distance evaluations, and the smallest ``distance - need`` seen at the samples."""

    ok: bool
    faults: tuple[PathFault, ...]
    evaluations: int
    min_slack: float


@dataclass
class _Evaluator:
    """Distances of the open gun at a pose, with the need of the rule where the TCP is."""

    scene: GunScene
    welds: np.ndarray
    params: GunAccessParams
    locals_: dict[int, Collider] = field(default_factory=dict)
    count: int = 0

    def near_weld(self, p: np.ndarray) -> int:
        if len(self.welds) == 0:
            return -1
        d = np.linalg.norm(self.welds - p, axis=1)
        i = int(np.argmin(d))
        return i if d[i] <= self.params.approach + self.params.exempt_radius else -1

    def slack(self, row: np.ndarray) -> tuple[float, float, str, str]:
        """(slack = distance - need, need, part, obstacle) of the open gun at ``row``."""
        self.count += 1
        t = pose_matrix(row)[None]
        p = row[:3]
        w = self.near_weld(p)
        col = self.scene.collider
        ds, gs, ws = col.distance(self.scene.open_structure, t)
        need_s, need_t = rules.gun_move_needs(self.params.gun_clearance, near_weld=w >= 0)
        if w < 0:
            tips = col
        else:
            if w not in self.locals_:
                self.locals_[w] = col.local(
                    self.welds[w],
                    self.scene.radius + self.params.approach + 1.0,
                    self.params.exempt_radius,
                )
            tips = self.locals_[w]
        dt, gt, wt = tips.distance(self.scene.open_tips, t)
        if ds[0] - need_s <= dt[0] - need_t:
            return (
                float(ds[0] - need_s),
                need_s,
                self.scene.open_structure.name_of(int(gs[0])),
                col.fixed.name_of(int(ws[0])) if ws[0] >= 0 else "",
            )
        return (
            float(dt[0] - need_t),
            need_t,
            self.scene.open_tips.name_of(int(gt[0])),
            tips.fixed.name_of(int(wt[0])) if wt[0] >= 0 else "",
        )


def check_tcp_path(
    scene: GunScene,
    path: np.ndarray | Sequence[Sequence[float]] | Sequence[np.ndarray],
    welds: np.ndarray,
    params: GunAccessParams,
    first_fault: bool = False,
) -> PathCheck:
    """Prove the open gun clear along ``path`` (rows ``[x, y, z, qw, qx, qy, qz]``), under the
    rule of the module docstring; ``welds`` (k, 3) are the weld points whose neighbourhood
    has the contact rule. With ``first_fault`` the check stops at the first fault (for
    callers that need only ``ok``: its ``min_slack`` then covers the samples seen)."""
    check = _check_path(scene, path, welds, params, first_fault=first_fault)
    assert check is not None
    return check


def _check_path(
    scene: GunScene,
    path: np.ndarray | Sequence[Sequence[float]] | Sequence[np.ndarray],
    welds: np.ndarray,
    params: GunAccessParams,
    first_fault: bool = False,
    abandon_at: float | None = None,
    memo: dict[bytes, tuple[float, float, str, str]] | None = None,
) -> PathCheck | None:
    """:func:`check_tcp_path`; ``None`` as soon as a sample's slack is at most
    ``abandon_at`` (a candidate that can no longer win, :func:`approach_move`). ``memo``
    keeps the slacks of rows already evaluated under the same ``welds`` (the weld pose every
    approach candidate starts from)."""
    rows = np.asarray(path, dtype=np.float64)
    ev = _Evaluator(scene, np.asarray(welds, dtype=np.float64).reshape(-1, 3), params)
    faults: list[PathFault] = []
    min_slack = math.inf
    r = scene.radius
    for seg in range(len(rows) - 1):
        a, b = rows[seg], rows[seg + 1]
        length = float(np.linalg.norm(b[:3] - a[:3]))
        turn = turn_angle(a[3:7] / np.linalg.norm(a[3:7]), b[3:7] / np.linalg.norm(b[3:7]))
        n = max(1, math.ceil(length / MAX_STEP), math.ceil(math.degrees(turn) / MAX_TURN))
        ss = np.linspace(0.0, 1.0, n + 1)
        values = []
        fault: PathFault | None = None
        for s in ss:
            row = interpolate(a, b, s)
            v = ev.slack(row) if memo is None else _memo_slack(ev, memo, row)
            values.append(v)
            min_slack = min(min_slack, v[0])
            if abandon_at is not None and v[0] <= abandon_at:
                return None
            if v[0] < 0 and fault is None:
                fault = PathFault(seg, float(s), v[0] + v[1], v[1], v[2], v[3])
                if first_fault:
                    return PathCheck(False, (fault,), ev.count, min_slack)
        if fault is None:
            # conservative advancement between the samples (both keep their need: slack >= 0)
            disp = (length + r * turn) / n
            for i in range(n):
                fault = _advance(ev, a, b, ss[i], ss[i + 1], values[i], values[i + 1], disp, seg)
                if fault is not None:
                    break
        if fault is not None:
            faults.append(fault)
            if first_fault:
                break
    return PathCheck(not faults, tuple(faults), ev.count, min_slack)


def _memo_slack(
    ev: _Evaluator, memo: dict[bytes, tuple[float, float, str, str]], row: np.ndarray
) -> tuple[float, float, str, str]:
    key = row.tobytes()
    v = memo.get(key)
    if v is None:
        v = memo[key] = ev.slack(row)
    else:
        ev.count += 1  # (an evaluation asked for, answered from the memo)
    return v


class SlackOf(Protocol):
    """What conservative advancement asks of a rule: at a TCP pose row, ``(slack = distance
    - need, need, gun part, obstacle)``."""

    def slack(self, row: np.ndarray) -> tuple[float, float, str, str]: ...


def prove_segment(
    ev: SlackOf,
    a: np.ndarray,
    b: np.ndarray,
    va: tuple[float, float, str, str],
    vb: tuple[float, float, str, str],
    radius: float,
    min_stretch: float = MIN_STRETCH,
) -> PathFault | None:
    """Conservative advancement over the whole segment ``a -> b`` (linear position, slerp),
    without the 2 mm / 1 degree samples of :func:`check_tcp_path`: ``va``, ``vb`` are
    ``ev.slack`` at the ends (both must keep their need); the stretch is halved until every
    piece is proved or a sample fails or a piece of at most ``min_stretch`` mm of gun
    displacement is still not proved. Sound only under a rule whose need does not change
    along the segment (:class:`weldpath.environment.gun_rrt.StrictRule`: one need
    everywhere); a sampling planner proves its edges with it, and the path it returns is
    checked with :func:`check_tcp_path`."""
    qa, qb = a[3:7] / np.linalg.norm(a[3:7]), b[3:7] / np.linalg.norm(b[3:7])
    disp = float(np.linalg.norm(b[:3] - a[:3])) + radius * turn_angle(qa, qb)
    return _advance(ev, a, b, 0.0, 1.0, va, vb, disp, 0, min_stretch)


def _advance(
    ev: SlackOf,
    a: np.ndarray,
    b: np.ndarray,
    s0: float,
    s1: float,
    v0: tuple[float, float, str, str],
    v1: tuple[float, float, str, str],
    disp: float,
    seg: int,
    min_stretch: float = MIN_STRETCH,
) -> PathFault | None:
    """Prove the stretch ``[s0, s1]`` (the gun moves at most ``disp`` mm over it) clear, or
    find where it is not; the need may differ at the two ends, so the larger one is used."""
    stack = [(s0, s1, v0, v1, disp)]
    while stack:
        s_a, s_b, va, vb, d = stack.pop()
        need = max(va[1], vb[1])
        da, db = va[0] + va[1], vb[0] + vb[1]  # distances
        if (da + db - d) / 2.0 >= need:
            continue
        if d <= min_stretch:
            return PathFault(seg, (s_a + s_b) / 2, min(da, db) - d / 2, need, va[2], va[3])
        sm = (s_a + s_b) / 2
        vm = ev.slack(interpolate(a, b, sm))
        if vm[0] < 0:
            return PathFault(seg, sm, vm[0] + vm[1], vm[1], vm[2], vm[3])
        stack += [(sm, s_b, vm, vb, d / 2), (s_a, sm, va, vm, d / 2)]
    return None


@dataclass(frozen=True)
class ApproachChoice:
    """The straight approach (and retract, the same move backwards) of the open gun at a
    weld: the unit ``direction`` (part frame) from the weld pose to the pre-position
    ``approach`` mm away, the pre-position's pose, the move's smallest slack (mm beyond its
    need) and whether it is ``along_axis``; ``direction`` is ``None`` when no candidate is
    clear (``check``: the best one's verdict)."""

    direction: np.ndarray | None
    pre_pose: np.ndarray | None
    slack: float
    along_axis: bool
    check: PathCheck | None


#: How far the fixed tip backs off the sheet (along -z) over an in-plane approach, mm: the
#: tip rests on the sheet at the weld, and sliding along it would touch the part outside the
#: exempt zone.
BACKOFF = 5.0


def approach_move(
    scene: GunScene,
    pose: np.ndarray,
    params: GunAccessParams,
    directions: int = 12,
    backoff: float = BACKOFF,
    prefer: np.ndarray | None = None,
) -> ApproachChoice:
    """Choose the approach / retract direction at the weld pose ``pose`` (4x4): ``directions``
    directions in the sheet's plane (the TCP frame's x-y plane; for a C-gun on a flange the
    clear ones point towards the free edge, out of the throat), each ``approach`` mm along the
    plane and ``backoff`` mm off the sheet, and the electrode axis backwards, ``approach`` mm
    (clear only where the open jaws let the moving tip stay off the sheet: ``approach`` below
    the opening). The pre-position must keep the rule away from any weld (every part, the
    tips too, ``gun_clearance`` from the workpiece), since the legs leave from there. The clear
    move with the largest smallest slack wins; with ``prefer`` (the previous weld's unit
    direction) the largest slack capped at ``margin_cap`` minus ``turn_weight`` per degree
    from it, so welds along a flange are approached alike and the legs between them need not
    swing the gun round."""
    weld = pose[:3, 3]
    z = pose[:3, 2]
    cands = []
    for a in np.linspace(0.0, 2 * math.pi, directions, endpoint=False):
        v = params.approach * (pose[:3, :3] @ np.array([math.cos(a), math.sin(a), 0.0]))
        v = v - backoff * z
        cands.append(v / np.linalg.norm(v) * 1.0)
    cands.append(-z)
    start = _row(pose)
    memo: dict[bytes, tuple[float, float, str, str]] = {}  # (every candidate starts at ``start``)
    ev = _Evaluator(scene, weld[None], params)
    pres: list[np.ndarray] = []
    turns: list[float] = []
    bounds: list[float] = []
    for k, d in enumerate(cands):
        pre = pose.copy()
        step = params.approach if k == len(cands) - 1 else math.hypot(params.approach, backoff)
        pre[:3, 3] = weld + step * d
        turn = 0.0
        if prefer is not None:
            turn = math.degrees(math.acos(max(-1.0, min(1.0, float(d @ prefer)))))
        # the slack at the pre-position, the move's last sample (kept in the memo for its
        # check): a candidate's score is at most it
        top = _memo_slack(ev, memo, interpolate(start, _row(pre), 1.0))[0]
        if prefer is not None:
            top = min(top, params.margin_cap) - params.turn_weight * turn
        pres.append(pre)
        turns.append(turn)
        bounds.append(top)
    best: ApproachChoice | None = None
    best_score = -math.inf
    best_k = len(cands)
    # The candidates in the order of those bounds, so that a good move is found first and the
    # rest are ruled out at their first samples. The winner is the move with the largest
    # score (clear ones before the others), the first candidate among equals, whatever the
    # order: it is the one every candidate checked to the end in turn would give.
    for k in sorted(range(len(cands)), key=lambda k: (-bounds[k], k)):
        d, pre, turn = cands[k], pres[k], turns[k]
        # Once a clear candidate is kept, one can win only with a larger score (or an equal one
        # and an earlier place), and a score is at most its bound and the smallest slack seen
        # (capped, less the turn with ``prefer``): a candidate is skipped, or stops at the
        # first sample that rules it out. Its check, when it wins, is complete.
        abandon_at: float | None = None
        if best is not None and best.direction is not None:
            if bounds[k] < best_score or (bounds[k] == best_score and k > best_k):
                continue
            line = best_score + (params.turn_weight * turn if prefer is not None else 0.0)
            # (an earlier candidate wins on an equal score: it stops only below the line)
            abandon_at = line if k > best_k else math.nextafter(line, -math.inf)
        res = _check_path(
            scene, [start, _row(pre)], weld[None], params, abandon_at=abandon_at, memo=memo
        )
        if res is None:
            continue
        if res.ok:  # the legs start at the pre-position: nothing may touch there
            free = check_tcp_path(scene, [_row(pre), _row(pre)], np.empty((0, 3)), params)
            if not free.ok:
                res = PathCheck(
                    False, free.faults, res.evaluations, min(res.min_slack, free.min_slack)
                )
        choice = ApproachChoice(
            d if res.ok else None, pre if res.ok else None, res.min_slack, k == len(cands) - 1, res
        )
        score = res.min_slack
        if prefer is not None and res.ok:
            score = min(res.min_slack, params.margin_cap) - params.turn_weight * turn
        if best is None or (res.ok, score, -k) > (best.direction is not None, best_score, -best_k):
            best, best_score, best_k = choice, score, k
    assert best is not None
    return best


# -- the closing stroke at a weld ---------------------------------------------------------


@dataclass(frozen=True)
class _Closing:
    """The slack of the gun's moving parts at a stroke position: the parts in the TCP frame
    placed at a pose row (the weld pose shifted by ``-u * opening`` along its z axis), the
    structure keeping ``gun_clearance`` from the whole workpiece, the tips not touching it
    outside the weld's exempt ball (the weld rule, :func:`rules.gun_weld_needs`)."""

    collider: Collider
    local: Collider
    structure: TriangleSet | None
    tips: TriangleSet | None
    need_s: float
    need_t: float

    def slack(self, row: np.ndarray) -> tuple[float, float, str, str]:
        t = pose_matrix(row)[None]
        best: tuple[float, float, str, str] = (math.inf, 0.0, "", "")
        for ts, col, need in (
            (self.structure, self.collider, self.need_s),
            (self.tips, self.local, self.need_t),
        ):
            if ts is None:
                continue
            d, g, w = col.distance(ts, t)
            s = float(d[0]) - need
            if s < best[0]:
                hit = col.fixed.name_of(int(w[0])) if w[0] >= 0 else ""
                best = (s, 0.0, ts.name_of(int(g[0])) if g[0] >= 0 else "", hit)
        return best  # (need 0: the slack is the distance advancement works on)


def check_closing(
    scene: GunScene, gun: object, pose: np.ndarray, weld: np.ndarray, params: GunAccessParams
) -> PathCheck:
    """Prove the closing stroke at the weld pose ``pose`` (4x4) clear: the moving parts
    (:attr:`weldpath.inputs.gun.GunPart.moving`) slide ``opening`` mm along the electrode
    axis from open to closed, and every position in between keeps the weld rule (the
    structure ``gun_clearance`` from the workpiece, the tips no contact outside the exempt
    ball round ``weld``), not only the open and closed ends the weld pose check sees.
    Samples at most :data:`MAX_STEP` mm apart, conservative advancement between them (a
    translation: no point moves farther than the stroke between two samples). A gun without
    moving parts is trivially clear. The faults' ``segment`` is 0 and ``s`` the stroke
    fraction."""
    from weldpath.inputs.gun import Gun

    assert isinstance(gun, Gun)

    def tset(tip: bool) -> TriangleSet | None:
        idx = [(i, p) for i, p in enumerate(gun.parts) if p.moving and p.tip == tip]
        if not idx:
            return None

        def make() -> TriangleSet:
            open_ = gun.in_tcp_frame()
            tri = np.concatenate([open_[p.start : p.stop] for _, p in idx])
            lab = np.concatenate([np.full(p.stop - p.start, i, dtype=np.int32) for i, p in idx])
            return TriangleSet(tri, lab, gun.part_names())

        return scene.gun_part_set(gun, ("moving", tip), make)

    structure, tips = tset(False), tset(True)
    if structure is None and tips is None:
        return PathCheck(True, (), 0, math.inf)
    w = np.asarray(weld, dtype=np.float64)
    local = scene.collider.local(w, scene.tip_reach + rules.TOUCH + 1.0, params.exempt_radius)
    need_s, need_t = rules.gun_weld_needs(params.gun_clearance)
    ev = _Closing(scene.collider, local, structure, tips, need_s, need_t)
    closed = pose.copy()
    closed[:3, 3] = pose[:3, 3] - gun.opening * pose[:3, 2]
    a, b = _row(pose), _row(closed)
    n = max(1, math.ceil(gun.opening / MAX_STEP))
    ss = np.linspace(0.0, 1.0, n + 1)
    values = [ev.slack(interpolate(a, b, float(s))) for s in ss]
    count = len(values)
    min_slack = min(v[0] for v in values)
    for s, v in zip(ss, values):
        if v[0] < 0:
            return PathCheck(
                False, (PathFault(0, float(s), v[0] + v[1], 0.0, v[2], v[3]),), count, min_slack
            )
    counter = _Counted(ev)
    for i in range(n):
        fault = _advance(
            counter, a, b, ss[i], ss[i + 1], values[i], values[i + 1], gun.opening / n, 0
        )
        if fault is not None:
            return PathCheck(False, (fault,), count + counter.count, min_slack)
    return PathCheck(True, (), count + counter.count, min_slack)


@dataclass
class _Counted:
    """An evaluator that counts its evaluations."""

    ev: SlackOf
    count: int = 0

    def slack(self, row: np.ndarray) -> tuple[float, float, str, str]:
        self.count += 1
        return self.ev.slack(row)
