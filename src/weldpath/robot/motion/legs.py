"""One joint-space leg of the arm: IK along the TCP guide, RRT-Connect where that fails.

The leg's TCP path (the gun's ``Leg.tcp_poses`` or the torch's waypoints with slerped
orientations, from weld pose to weld pose) is resampled into steps of at most ``step_mm`` and
``step_deg`` (:func:`resample`). At every sample every IK solution (all branches and turns,
inside the joint limits) is computed, and the guide follows the one nearest the previous
sample's (largest axis change), from the from-weld's chosen axes (:func:`follow`). A change
above ``max_jump_deg`` ends the guide (a gap in the reach, a wrist flip). It must end on the
to-weld's chosen axes exactly: a guide that arrives in another configuration has failed.

The guide's samples are merged into as few straight joint segments as the tolerances allow
(FK within ``merge_mm`` of the TCP samples, joints within ``merge_deg``), each segment then
proven by the scene (:class:`ArmValidity`); where a merged segment is not clear, its samples'
own segments are checked one by one, and the first that is not clear ends the proven guide.

Where the guide fails, it is followed as far as it is proven from both ends (forwards from
the from-weld, backwards from the to-weld), and RRT-Connect
(:func:`~weldpath.robot.motion.rrt.rrt_connect`, with its shortcut pass) joins the two proven
parts; the legs' straight approach and retract (the first and last TCP segments, ``zone``)
are never replanned: they are followed by the guide, the gun exempt there as the gun rule
allows (``gun_exempt``), and a leg whose approach or retract the guide cannot follow has no
joint path. When both guides are proven all the way but arrive in the other end's wrong
configuration, RRT-Connect replans everything between the retract and the approach.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from weldpath.robot.motion.params import ArmLegParams
from weldpath.robot.motion.rrt import RRTResult, rrt_connect
from weldpath.robot.rotations import quaternion_to_matrix, slerp

log = logging.getLogger(__name__)

#: why a leg has no joint path
GAP = "the guide has a gap (no IK solution within the jump limit) in the approach or retract"
BLOCKED = "the approach or retract is not clear for the arm"
NO_PATH = "RRT-Connect found no path"
AT_WELD = "the arm is not clear at a weld pose of the leg"
MISMATCH = "a weld's axes do not put the TCP on the leg's end pose"
#: rad: how close a weld's axes must be to an IK solution of the leg's end pose
END_TOL = 1e-4
FREE_END = "the guide to or from home is not proven and home has no axes to plan to"


class ArmValidity(Protocol):
    """What the legs ask the arm's collision scene
    (``weldpath.robot.collision.ArmScene``): joint vectors ``q`` (N, 6) rad clear, and the
    straight joint segment between two proven clear (its verdict's ``clear``);
    ``gun_exempt``: the gun may touch the part near the welds, as the gun rule allows."""

    def clear(self, q: np.ndarray, gun_exempt: bool = False) -> np.ndarray: ...

    def segment_clear(self, q0: np.ndarray, q1: np.ndarray, gun_exempt: bool = False) -> Any: ...


@dataclass(frozen=True)
class Verdict:
    """A segment verdict (what :class:`LimitsOnly` answers)."""

    clear: bool


class LimitsOnly:
    """An :class:`ArmValidity` that knows the joint limits only (no collision geometry):
    what the legs use when there is no collision scene. It proves nothing about collisions;
    the plan says so (``statistics.arm.legs.collision_checked``)."""

    collision = False

    def __init__(self, lower: np.ndarray, upper: np.ndarray) -> None:
        self.lower = np.asarray(lower, dtype=np.float64)
        self.upper = np.asarray(upper, dtype=np.float64)

    def clear(self, q: np.ndarray, gun_exempt: bool = False) -> np.ndarray:
        q = np.asarray(q, dtype=np.float64).reshape(-1, 6)
        return np.asarray(np.all((q >= self.lower) & (q <= self.upper), axis=1))

    def segment_clear(self, q0: np.ndarray, q1: np.ndarray, gun_exempt: bool = False) -> Verdict:
        return Verdict(bool(self.clear(np.array([q0, q1])).all()))


#: degrees per axis between the points a long RRT segment is first tested at
COARSE_DEG = 4.0


class _ForRRT:
    """RRT-Connect's :class:`~weldpath.robot.motion.rrt.Validity` on a scene: joint limits
    and collisions, the gun not exempt (RRT never plans near the welds).

    A segment longer than two :data:`COARSE_DEG` steps is first tested at its inner points
    :data:`COARSE_DEG` apart by the point rule (``valid``: the scene's ``clear``, the same
    rule the segment test holds at every sample), and refused at once when one fails: a
    shortcut through the part then costs a few cheap point queries instead of the proof's
    0.5 degree sweep up to the collision. A segment that passes is proven as before."""

    def __init__(self, scene: ArmValidity, lower: np.ndarray, upper: np.ndarray) -> None:
        self.scene, self.limits = scene, LimitsOnly(lower, upper)

    def valid(self, qs: np.ndarray) -> np.ndarray:
        q = np.asarray(qs, dtype=np.float64).reshape(-1, 6)
        ok = self.limits.clear(q)
        if ok.any():
            ok[ok] = np.asarray(self.scene.clear(q[ok]), dtype=bool)
        return ok

    def valid_segment(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        if not self.limits.segment_clear(q0, q1).clear:
            return False
        a, b = np.asarray(q0, dtype=np.float64), np.asarray(q1, dtype=np.float64)
        n = math.ceil(float(np.abs(b - a).max()) / math.radians(COARSE_DEG))
        if n >= 3:
            # coarse to fine (the middle first, then the quarters, ...), a few at a time
            order = sorted(range(1, n), key=lambda i: (_level(i, n), i))
            for k in range(0, len(order), 4):
                s = np.array(order[k : k + 4], dtype=np.float64) / n
                if not self.valid(a + s[:, None] * (b - a)).all():
                    return False
        return bool(self.scene.segment_clear(q0, q1).clear)


def _level(i: int, n: int) -> int:
    """How fine the point ``i / n`` is: the number of halvings of [0, 1] before an interval
    of length ``1 / n`` round it holds a dyadic point of that level (0: the middle)."""
    x, level, step = i / n, 0, 0.5
    while step > 0.5 / n:
        if abs(x / step - round(x / step)) * step <= 0.5 / n:
            return level
        level, step = level + 1, step / 2
    return level


@dataclass(frozen=True, eq=False)
class JointLeg:
    """The joint path of one leg.

    Attributes
    ----------
    path
        (k, 6) rad from the from-weld's axes to the to-weld's, linear between rows; ``None``
        when none was proven (``reason`` says why).
    reason
        ``None``, or why there is no path.
    guided
        The whole path is the TCP guide (no RRT).
    rrt
        The RRT-Connect query where the guide failed, else ``None``.
    samples
        Guide samples along the TCP path.
    """

    path: np.ndarray | None
    reason: str | None
    guided: bool
    rrt: RRTResult | None
    samples: int


def pose_matrices(rows: np.ndarray) -> np.ndarray:
    """(M, 4, 4) of TCP rows ``[x, y, z, qw, qx, qy, qz]`` (M, 7)."""
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 7)
    out = np.broadcast_to(np.eye(4), (len(r), 4, 4)).copy()
    for k, row in enumerate(r):
        out[k, :3, :3] = quaternion_to_matrix(row[3:])
        out[k, :3, 3] = row[:3]
    return out


def _angle(q0: np.ndarray, q1: np.ndarray) -> float:
    """Rotation angle between two unit quaternions, rad."""
    d = abs(float(np.dot(q0, q1)) / (np.linalg.norm(q0) * np.linalg.norm(q1)))
    return 2.0 * math.acos(min(d, 1.0))


def resample(rows: np.ndarray, step_mm: float, step_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """TCP poses (S, 4, 4) along ``rows`` (M, 7) (linear in position, slerp in rotation),
    at most ``step_mm`` and ``step_deg`` apart, every row included; and (S - 1,) the row
    segment each sample step lies on."""
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 7)
    out = [r[0]]
    seg: list[int] = []
    for k in range(len(r) - 1):
        a, b = r[k], r[k + 1]
        dist = float(np.linalg.norm(b[:3] - a[:3]))
        ang = math.degrees(_angle(a[3:], b[3:]))
        n = max(1, math.ceil(dist / step_mm - 1e-9), math.ceil(ang / step_deg - 1e-9))
        for i in range(1, n + 1):
            t = i / n
            row = np.empty(7)
            row[:3] = a[:3] + t * (b[:3] - a[:3])
            row[3:] = b[3:] if i == n else slerp(a[3:], b[3:], t)
            out.append(row)
            seg.append(k)
    return np.array(out), np.array(seg, dtype=np.int64)


def follow(
    q: np.ndarray, ok: np.ndarray, q0: np.ndarray, max_jump: float, end: np.ndarray | None = None
) -> np.ndarray:
    """The guide's joint vectors (n, 6), n <= S: from ``q0`` at sample 0, at each next sample
    the solution (of ``q`` (S, K, 6) where ``ok`` (S, K)) nearest the last one by the largest
    axis change, while that change is at most ``max_jump``; at the last sample ``end``
    itself (when given and within the jump; else the guide stops before it)."""
    s = len(q)
    out = [np.asarray(q0, dtype=np.float64)]
    for i in range(1, s):
        prev = out[-1]
        if i == s - 1 and end is not None:
            if np.abs(end - prev).max() <= max_jump:
                out.append(np.asarray(end, dtype=np.float64))
            break
        cand = q[i][ok[i]]
        if not len(cand):
            break
        d = np.abs(cand - prev).max(axis=1)
        k = int(np.argmin(d))
        if d[k] > max_jump:
            break
        out.append(cand[k])
    return np.array(out)


def _chords(
    kin: Any, placement: Any, qs: np.ndarray, tcp: np.ndarray, zone: np.ndarray,
    p: ArmLegParams,
) -> list[int]:  # fmt: skip
    """Indices of the samples kept: greedy longest segments within the merge tolerances,
    never across a change of ``zone``."""
    n = len(qs)
    keep = [0]
    i = 0
    tol_q = math.radians(p.merge_deg)
    while i < n - 1:
        j = i + 1
        while j + 1 < n and zone[j] == zone[i]:
            c = j + 1
            inner = np.arange(i + 1, c)
            lens = np.linalg.norm(np.diff(qs[i : c + 1], axis=0), axis=1)
            cum = np.cumsum(lens)
            if cum[-1] <= 0:
                j = c
                continue
            t = cum[: len(inner)] / cum[-1]
            chord = qs[i] + t[:, None] * (qs[c] - qs[i])
            if np.abs(chord - qs[inner]).max() > tol_q:
                break
            flange = kin.fk(chord)
            pos = placement.tcp_poses(flange)[:, :3, 3]
            if np.linalg.norm(pos - tcp[inner, :3, 3], axis=1).max() > p.merge_mm:
                break
            j = c
        keep.append(j)
        i = j
    return keep


#: a proven guide: (sample position, joint vector) rows; refined rows sit between samples
Rows = list[tuple[float, np.ndarray]]


def _refine(
    kin: Any, placement: Any, rows: np.ndarray, k: int, qa: np.ndarray, qb: np.ndarray,
    p: ArmLegParams,
) -> np.ndarray | None:  # fmt: skip
    """The guide between samples ``k`` and ``k + 1`` at ``p.refine`` times finer steps
    (the joint path then keeps closer to the TCP path, as the gun stage proved it): (r - 1, 6)
    inner joint vectors, or ``None`` if IK is not continuous there."""
    n = p.refine
    a, b = rows[k], rows[k + 1]
    fine = np.empty((n + 1, 7))
    for i in range(n + 1):
        t = i / n
        fine[i, :3] = a[:3] + t * (b[:3] - a[:3])
        fine[i, 3:] = slerp(a[3:], b[3:], t)
    res = kin.ik(placement.flange_poses(pose_matrices(fine)), turns=True)
    ok = res.valid & kin.model.within_limits(np.where(np.isfinite(res.q), res.q, 0.0))
    q = follow(res.q, ok, qa, p.max_jump, qb)
    return q[1:-1] if len(q) == n + 1 else None


def proven_prefix(
    kin: Any,
    placement: Any,
    qs: np.ndarray,
    rows: np.ndarray,
    zone: np.ndarray,
    scene: ArmValidity,
    p: ArmLegParams,
) -> tuple[Rows, int]:
    """(rows, last proven sample): the guide ``qs`` (n, 6) at the TCP samples ``rows``
    (S, 7), merged into segments (module docstring) and proven from sample 0 on; a single
    sample step that is not proven is tried once more at finer steps (:func:`_refine`).
    ``-1`` when sample 0 is not clear."""
    if not len(qs) or not bool(scene.clear(qs[:1], gun_exempt=bool(zone[0]))[0]):
        log.debug("guide: its first joint vector is not clear")
        return [], -1
    tcp = pose_matrices(rows[: len(qs)])
    keep = _chords(kin, placement, qs, tcp, zone, p)
    out: Rows = [(0.0, qs[0])]
    for i, j in itertools.pairwise(keep):
        exempt = bool(zone[i])
        verdict = scene.segment_clear(qs[i], qs[j], gun_exempt=exempt)
        if verdict.clear:
            out.append((float(j), qs[j]))
            continue
        for k in range(i, j):  # the merged segment failed: its samples' own segments
            if j > i + 1:
                verdict = scene.segment_clear(qs[k], qs[k + 1], gun_exempt=exempt)
            if verdict.clear:
                out.append((float(k + 1), qs[k + 1]))
                continue
            inner = _refine(kin, placement, rows, k, qs[k], qs[k + 1], p) if p.refine > 1 else None
            chain = None if inner is None else np.vstack([qs[k], inner, qs[k + 1]])
            if chain is None or not all(
                scene.segment_clear(u, v, gun_exempt=exempt).clear
                for u, v in itertools.pairwise(chain)
            ):
                log.debug("guide: not clear after sample %d of %d: %s", k, len(qs), verdict)
                return out, k
            m = len(chain) - 1
            out += [(k + f / m, chain[f]) for f in range(1, m + 1)]
    return out, int(out[-1][0])


def plan_joint_leg(
    kin: Any,
    placement: Any,
    rows: np.ndarray,
    zone_rows: tuple[bool, bool],
    q_start: np.ndarray | None,
    q_goal: np.ndarray | None,
    scene: ArmValidity,
    rng: np.random.Generator,
    params: ArmLegParams | None = None,
) -> JointLeg:
    """The joint path of one leg (module docstring): ``rows`` (M, 7) the TCP path in the
    part frame; ``zone_rows``: the first / last row segment is a weld's straight retract /
    approach; ``q_start``/``q_goal`` (6,) rad the welds' chosen axes (``None``: home, a
    free end, followed by the guide only)."""
    p = params or ArmLegParams()
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 7)
    if q_start is None and q_goal is not None:  # plan it backwards
        back = plan_joint_leg(kin, placement, r[::-1], zone_rows[::-1], q_goal, None, scene,
                              rng, p)  # fmt: skip
        path = None if back.path is None else back.path[::-1].copy()
        return JointLeg(path, back.reason, back.guided, back.rrt, back.samples)
    assert q_start is not None
    samples, seg = resample(r, p.step_mm, p.step_deg)
    s = len(samples)
    last = len(r) - 2
    zone = np.array([(zone_rows[0] and k == 0) or (zone_rows[1] and k == last) for k in seg])
    zone = np.concatenate([zone, zone[-1:]]) if len(zone) else np.zeros(1, dtype=bool)
    res = kin.ik(placement.flange_poses(pose_matrices(samples)), turns=True)
    ok = res.valid & kin.model.within_limits(np.where(np.isfinite(res.q), res.q, 0.0))
    ends = [(0, q_start)] + ([(s - 1, q_goal)] if q_goal is not None else [])
    for i, q in ends:
        cand = res.q[i][ok[i]]
        if not len(cand) or np.abs(cand - q).max(axis=1).min() > END_TOL:
            return JointLeg(None, MISMATCH, False, None, s)
    fwd = follow(res.q, ok, q_start, p.max_jump, q_goal)
    head, f = proven_prefix(kin, placement, fwd, samples, zone, scene, p)
    if f == s - 1 and len(fwd) == s and (q_goal is None or np.array_equal(fwd[-1], q_goal)):
        return JointLeg(np.array([q for _, q in head]), None, True, None, s)
    if q_goal is None:
        return JointLeg(None, AT_WELD if f < 0 else FREE_END, False, None, s)
    # the proven guide from the other end (reversed samples), then RRT-Connect in between
    bwd = follow(res.q[::-1], ok[::-1], q_goal, p.max_jump, None)
    zone_rev = np.concatenate([zone[-2::-1], zone[:1]]) if s > 1 else zone
    behind, g = proven_prefix(kin, placement, bwd, samples[::-1].copy(), zone_rev, scene, p)
    b = s - 1 - g  # first sample of the proven suffix
    tail_rows = [(s - 1 - x, q) for x, q in reversed(behind)]
    # the retract ends at sample ``lead``, the approach starts at ``tail``
    lead = int(np.argmin(zone[:-1])) if not zone[:-1].all() else s - 1
    tail = s - 1 - int(np.argmin(zone_rev[:-1])) if not zone_rev[:-1].all() else 0
    if f < 0 or g < 0:
        return JointLeg(None, AT_WELD, False, None, s)
    if f < lead or b > tail:
        gap = len(fwd) - 1 < lead or s - len(bwd) > tail
        return JointLeg(None, GAP if gap else BLOCKED, False, None, s)
    if f >= b:  # both proven past each other, in different configurations
        f, b = lead, tail
        if f >= b:
            return JointLeg(None, GAP, False, None, s)
    start = [q for x, q in head if x <= f]
    end = [q for x, q in tail_rows if x >= b]
    lower, upper = kin.model.lower, kin.model.upper
    rrt = rrt_connect(start[-1], end[0], lower, upper, _ForRRT(scene, lower, upper), rng, p.rrt)
    if not rrt.success:
        return JointLeg(None, NO_PATH, False, rrt, s)
    path = np.vstack([np.array(start), rrt.path[1:-1], np.array(end)])
    return JointLeg(path, None, False, rrt, s)


class GunRule:
    """The arm's scene (:class:`weldpath.robot.collision.ArmScene`) as an
    :class:`ArmValidity` under the gun rule: the links always
    ``arm_clearance`` from the part; the gun ``gun_clearance`` from it, except within
    ``approach + exempt_radius`` of the leg's two welds, where it may come as close as contact
    (measured with the ``exempt_radius`` ball round that weld cut out,
    :class:`weldpath.robot.collision.GunZones`):
    the rule ``weldpath check`` proves every ``axes_path`` under
    (:func:`weldpath.check.arm.check_axes_path`). :meth:`for_leg` sets the two welds.

    ``clear`` at a weld pose (``gun_exempt``) exempts the gun, which the gun stage proved
    there; elsewhere a joint vector is checked as the zero-length segment."""

    collision = True

    def __init__(self, scene: Any, zones: Any = None) -> None:
        self.scene, self.zones = scene, zones

    def for_leg(self, welds: np.ndarray, near: float | None = None) -> GunRule:
        """The rule for one leg: the zones of ``welds`` (k, 3) only (``near``: their radius,
        the point torch's per leg, :func:`torch_near`)."""
        if self.zones is None:
            return self
        w = np.asarray(welds, dtype=np.float64).reshape(-1, 3)
        z = dataclasses.replace(self.zones, welds=w)
        if near is not None:
            z = dataclasses.replace(z, near=float(near))
        return GunRule(self.scene, z)

    def clear(self, q: np.ndarray, gun_exempt: bool = False) -> np.ndarray:
        q = np.asarray(q, dtype=np.float64).reshape(-1, 6)
        if gun_exempt or self.zones is None:
            return np.asarray(self.scene.clear(q, gun_exempt=gun_exempt), dtype=bool)
        return np.array([self.segment_clear(x, x).clear for x in q], dtype=bool)

    def segment_clear(self, q0: np.ndarray, q1: np.ndarray, gun_exempt: bool = False) -> Any:
        return self.scene.segment_clear(q0, q1, zones=self.zones)
