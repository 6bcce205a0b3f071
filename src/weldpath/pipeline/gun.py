"""The gun stage: the whole spot-welding gun at every weld and along every leg (issue 15).

With ``--gun NAME|gun.toml`` (``[gun] name``) the paper's point torch becomes a real gun:

1. **Accessibility** (:func:`gun_welds`): at every joint the search of
   :mod:`weldpath.environment.gun_access` turns the gun about the electrode axis (and tilts it
   within ``tilt_max``) and tests the whole gun, open and closed, with exact mesh-mesh
   distances. A joint where no orientation is clear is unreachable (reason
   :data:`~weldpath.model.plan.REASON_GUN`). The pose is chosen by clearance margin and by
   continuity with the previous joint of the input (the legs' ends depend on it, so it is fixed
   before the order is known).
2. **Closing, approach and retract** (same function): the closing stroke of the moving
   electrode at the chosen pose, proven clear at every jaw position between open and closed
   (:func:`weldpath.environment.gun_moves.check_closing`; not clear: ``approach move not
   clear``), and the straight move of the open gun between the
   weld pose and a pre-position ``approach`` mm away, its direction searched
   (:func:`weldpath.environment.gun_moves.approach_move`: in the sheet's plane towards the free
   edge for a C-gun on a flange, or back along the axis; the previous weld's direction
   preferred, so neighbours are approached alike). No clear direction, or a
   pre-position the grid planners cannot join: unreachable (``approach move not clear``). The
   legs then run between the pre-positions.
3. **Legs** (:func:`gun_legs`): every leg's TCP poses, weld pose -> pre-position -> the grid
   path, its orientation slerped between the two pre-positions -> pre-position -> weld pose,
   proven clear for the open gun by :func:`weldpath.environment.gun_moves.check_tcp_path`
   (samples 2 mm and 1 degree apart, conservative advancement between them). A leg that is not
   proven clear is repaired: other orientation profiles, then retreats beyond the
   pre-positions, then a sampling planner in the TCP's pose space
   (:func:`weldpath.environment.gun_rrt.repair_leg`: RRT-Connect over position and rotation
   with a shortcut pass, seeded by the run's seed and the leg's index). A leg still not
   proven clear is listed in ``gun.unproven_legs`` and carries no ``tcp_poses``.

Leg lengths for sequencing stay TCP path lengths.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from weldpath.environment import Environment
from weldpath.environment.gun_access import GunAccessParams
from weldpath.environment.gun_rrt import PoseRepairParams
from weldpath.inputs import Joint, Workpiece
from weldpath.model.plan import (
    REASON_APPROACH,
    REASON_GUN,
    FileRef,
    GunRecord,
    GunWeld,
    Plan,
    Unreachable,
)
from weldpath.util.builder import check_types

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class GunParams:
    """The ``[gun]`` section: which gun, and how its accessibility is searched.

    Attributes
    ----------
    name
        A built-in gun (``c-gun``, ``x-gun``) or a ``gun.toml`` file; ``None`` (default): the
        paper's point torch, no gun stage.
    access
        The search and the rule (:class:`~weldpath.environment.gun_access.GunAccessParams`:
        rotations, tilt cone, gun clearance, exempt radius, approach distance).
    workers
        Processes for the accessibility search (``None``: one per core; 1: in this process;
        the result does not depend on it).
    repair
        The pose-space repair of legs no orientation profile or retreat clears
        (:class:`~weldpath.environment.gun_rrt.PoseRepairParams`, the ``repair_*`` keys).
    reroute_rounds
        While legs of the route are not proven clear for the gun, the order is sought again
        without the pairs of those legs (their legs are never used again) and the new legs
        are proven, at most this many times; the plan with the fewest unproven legs, then the
        shortest, is kept (0: off); a round that finds no fewer stops it. Not in the paper
        (its torch is a point). It helps where one pair is the trouble; on biw (300 and 1,000
        welds) the unproven legs join weld groups whose every crossing fails for the C-gun,
        so one round finds no fewer and the first plan is kept (docs/gun.md).
    """

    name: str | None = None
    access: GunAccessParams = field(default_factory=GunAccessParams)
    workers: int | None = None
    repair: PoseRepairParams = field(default_factory=PoseRepairParams)
    reroute_rounds: int = 3

    def __post_init__(self) -> None:
        check_types(self)
        from weldpath.errors import ParameterError

        if self.workers is not None and self.workers < 1:
            raise ParameterError(f"gun workers must be >= 1, got {self.workers}")
        if self.reroute_rounds < 0:
            raise ParameterError(f"gun reroute_rounds must be >= 0, got {self.reroute_rounds}")


@dataclass
class GunStage:
    """The gun of one run: the gun, its scene against the workpiece and the welds' poses."""

    gun: Any
    scene: Any
    params: GunAccessParams
    welds: dict[str, GunWeld]
    poses: dict[str, np.ndarray]  #: the chosen TCP pose (4x4) at every reachable weld
    pre: dict[str, np.ndarray]  #: the pre-position's TCP pose (4x4)


def _row(t: np.ndarray) -> np.ndarray:
    from weldpath.inputs.gun.model import quaternion_of_matrix

    return np.concatenate([t[:3, 3], quaternion_of_matrix(t[:3, :3])])


def gun_welds(
    env: Environment,
    workpiece: Workpiece,
    joints: Sequence[Joint],
    points: np.ndarray,
    p: GunParams,
    adjust: Callable[..., tuple[list[Any], dict[str, tuple[str, str]]]] | None = None,
) -> tuple[GunStage, np.ndarray, tuple[Unreachable, ...], tuple[str, ...]]:
    """Steps 1 and 2 of the module docstring for ``joints`` (those with a virtual joint,
    ``points`` their virtual joints (n, 3)). Returns the stage, the route points (n, 3): the
    pre-positions (rows of unreachable joints unchanged), the unreachable joints and notes.

    ``adjust(access, scene, gun, access_params, normals)``: between the search and the
    approach moves, may replace the chosen poses (the robot arm's reach:
    :mod:`weldpath.pipeline.arm`) and returns the welds it cannot serve, id -> (reason,
    note)."""
    from weldpath.environment.gun_access import gun_access, prepare_gun_scene
    from weldpath.environment.gun_moves import approach_move, check_closing
    from weldpath.environment.motion import join_endpoint
    from weldpath.inputs.gun import get_gun
    from weldpath.pipeline.approach import unit_normals

    assert p.name is not None
    gun = get_gun(p.name)
    names = [s.path.name for s in workpiece.sources]
    scene = prepare_gun_scene(gun, workpiece.triangles, workpiece.mesh_index, names)
    normals = unit_normals(joints, points, workpiece.triangles)
    positions = np.array([j.position for j in joints], dtype=np.float64).reshape(-1, 3)
    ids = [j.id for j in joints]
    workers = p.workers or os.cpu_count() or 1
    access = gun_access(scene, ids, positions, normals, p.access, workers=workers, gun=gun)
    refused: dict[str, tuple[str, str]] = {}
    if adjust is not None:
        access, refused = adjust(access, scene, gun, p.access, normals)
    lost: list[Unreachable] = []
    notes: list[str] = []
    welds: dict[str, GunWeld] = {}
    poses: dict[str, np.ndarray] = {}
    pre: dict[str, np.ndarray] = {}
    out = np.array(points, dtype=np.float64, copy=True)
    tol = 1e-9 * max(1.0, env.grid.cell)
    prefer: np.ndarray | None = None  # (the last weld's approach: neighbours approached alike)
    for k, acc in enumerate(access):
        if acc.pose is None:
            lost.append(Unreachable(acc.id, REASON_GUN))
            notes.append(
                f"joint {acc.id}: the gun collides at every orientation (best clearance "
                f"{acc.best_clearance:.1f} mm, {acc.part} against {acc.obstacle})"
            )
            continue
        if acc.id in refused:
            lost.append(Unreachable(acc.id, refused[acc.id][0]))
            notes.append(refused[acc.id][1])
            continue
        closing = check_closing(scene, gun, acc.pose, positions[k], p.access)
        if not closing.ok:
            f = closing.faults[0]
            lost.append(Unreachable(acc.id, REASON_APPROACH))
            notes.append(
                f"joint {acc.id}: the closing stroke of the gun is not clear (its {f.part} "
                f"comes {f.distance:.2f} mm from {f.obstacle} at {100 * f.s:.0f} % of the "
                "stroke)"
            )
            continue
        move = acc.move  # (chosen by the arm's reach stage, which tested the arm along it)
        if move is None:
            move = approach_move(scene, acc.pose, p.access, prefer=prefer)
        if move.direction is None or move.pre_pose is None:
            lost.append(Unreachable(acc.id, REASON_APPROACH))
            notes.append(f"joint {acc.id}: no straight approach of the open gun is clear")
            continue
        point = move.pre_pose[:3, 3]
        if join_endpoint(env, point, tol) is None:
            lost.append(Unreachable(acc.id, REASON_APPROACH))
            notes.append(
                f"joint {acc.id}: the gun's pre-position is not in a free cell the legs reach"
            )
            continue
        out[k] = point
        prefer = np.asarray(move.direction, dtype=np.float64)
        poses[acc.id] = acc.pose
        pre[acc.id] = move.pre_pose
        welds[acc.id] = GunWeld(
            acc.id,
            acc.rotation,
            acc.tilt,
            acc.tilt_direction,
            acc.margin,
            acc.free_intervals,
            acc.free_degrees,
            _row(move.pre_pose),
            np.asarray(move.direction, dtype=np.float64),
            acc.flipped,
        )
    log.info(
        "gun %s: %d of %d welds reachable with a clear approach",
        gun.name,
        len(welds),
        len(access),
    )
    return GunStage(gun, scene, p.access, welds, poses, pre), out, tuple(lost), tuple(notes)


#: How the gun's orientation goes along a leg: slerped by arc length between the two
#: pre-positions, held at the first one's and turned in place at the end, or turned in place
#: at the start and held at the second one's.
PROFILES = ("slerp", "turn-at-end", "turn-at-start")


def _with_profile(waypoints: np.ndarray, profile: str) -> np.ndarray:
    """The leg's waypoints for an orientation ``profile``: a turn in place repeats the point it
    turns at (a zero-length segment, so the TCP poses still follow the waypoints)."""
    wp = np.asarray(waypoints, dtype=np.float64)
    if profile == "turn-at-end":
        return np.vstack([wp, wp[-1:]])
    if profile == "turn-at-start":
        return np.vstack([wp[:1], wp])
    return wp


def _leg_rows(
    stage: GunStage, a: str, b: str, waypoints: np.ndarray, profile: str = "slerp"
) -> np.ndarray:
    """TCP poses of one leg: weld pose a, pre-position a, the path (orientation by
    ``profile``, :data:`PROFILES`, over ``waypoints`` as :func:`_with_profile` gives them),
    pre-position b, weld pose b."""
    from weldpath.environment.gun_moves import interpolate

    ends = [stage.pre.get(a), stage.pre.get(b)]
    qa = _row(ends[0]) if ends[0] is not None else None
    qb = _row(ends[1]) if ends[1] is not None else None
    if qa is None and qb is None:
        raise ValueError("a leg between two homes")
    qa = qa if qa is not None else qb
    qb = qb if qb is not None else qa
    assert qa is not None and qb is not None
    wp = np.asarray(waypoints, dtype=np.float64)
    seg = np.linalg.norm(np.diff(wp, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    s = s / s[-1] if s[-1] > 0 else np.zeros_like(s)
    if profile == "turn-at-end":  # qa until the last row, the turn on the repeated point
        s = np.zeros(len(wp))
        s[-1] = 1.0
    elif profile == "turn-at-start":
        s = np.ones(len(wp))
        s[0] = 0.0
    rows = []
    if a in stage.poses:
        rows.append(_row(stage.poses[a]))
    for point, t in zip(wp, s):
        r = interpolate(qa, qb, float(t))
        r[:3] = point
        rows.append(r)
    if b in stage.poses:
        rows.append(_row(stage.poses[b]))
    return np.array(rows)


#: mm: how far beyond the pre-positions a repaired leg retreats, tried in this order (0: the
#: planned path itself, with the other orientation profiles)
RETREATS = (0.0, 50.0, 100.0, 200.0, 400.0)


def _retreat(
    stage: GunStage, env: Environment, leg: Any, welds: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """A repair of a leg the slerped grid path does not clear: first the planned path with the
    other orientation profiles (:data:`PROFILES`), then the gun backs off further along each
    end's approach direction (:data:`RETREATS`), crosses over there and comes back in, with
    each profile; (waypoints, TCP poses) of the first leg that keeps the TCP's segment rule
    and is proven clear for the gun, or ``None``."""
    from weldpath.environment.gun_moves import check_tcp_path
    from weldpath.environment.motion import segment_acceptable_in

    ends = []
    for jid, point in ((leg.from_id, leg.waypoints[0]), (leg.to_id, leg.waypoints[-1])):
        w = stage.welds.get(jid)
        ends.append(
            (np.asarray(point, dtype=np.float64), None if w is None else w.approach_direction)
        )
    for r in RETREATS:
        if r == 0.0:
            path = np.asarray(leg.waypoints, dtype=np.float64)
        else:
            pts = [ends[0][0]]
            if ends[0][1] is not None:
                pts.append(ends[0][0] + r * ends[0][1])
            if ends[1][1] is not None:
                pts.append(ends[1][0] + r * ends[1][1])
            pts.append(ends[1][0])
            path = np.array(pts)
            if not all(segment_acceptable_in(env, a, b) for a, b in itertools.pairwise(path)):
                continue
        for profile in PROFILES:
            if r == 0.0 and profile == "slerp":
                continue  # (the path as planned: it failed)
            wp = _with_profile(path, profile)
            rows = _leg_rows(stage, leg.from_id, leg.to_id, wp, profile)
            if check_tcp_path(stage.scene, rows, welds, stage.params, first_fault=True).ok:
                return wp, rows
    return None


def _pose_repair(
    stage: GunStage,
    env: Environment,
    leg: Any,
    welds: np.ndarray,
    repair: PoseRepairParams,
    rng: np.random.Generator,
) -> tuple[tuple[np.ndarray, np.ndarray] | None, Any]:
    """The pose-space repair of a leg (:func:`weldpath.environment.gun_rrt.repair_leg`)
    between its two pre-position poses, inside the grid's box and under the TCP's segment
    rule, spliced between the weld poses and proven with the check's own test:
    ((waypoints, TCP poses) or ``None``, the search's :class:`PoseRepair`)."""
    from weldpath.environment.gun_moves import check_tcp_path
    from weldpath.environment.gun_rrt import repair_leg
    from weldpath.environment.motion import segment_acceptable_in

    rows = _leg_rows(stage, leg.from_id, leg.to_id, leg.waypoints)
    head = 1 if leg.from_id in stage.poses else 0
    tail = len(rows) - (1 if leg.to_id in stage.poses else 0)
    grid = env.grid
    half = 0.5 * grid.cell
    bounds = (
        np.asarray(grid.origin, dtype=np.float64) - half,
        np.asarray(grid.origin, dtype=np.float64)
        + (np.array(grid.shape, dtype=np.float64) - 0.5) * grid.cell,
    )
    found = repair_leg(
        stage.scene,
        rows[head],
        rows[tail - 1],
        np.asarray(leg.waypoints, dtype=np.float64),
        stage.params,
        repair,
        rng,
        bounds=bounds,
        segment_ok=lambda p, q: segment_acceptable_in(env, p, q),
    )
    if found.path is None:
        return None, found
    new = np.vstack([rows[:head], found.path, rows[tail:]])
    if not check_tcp_path(stage.scene, new, welds, stage.params, first_fault=True).ok:
        log.warning("the pose-space repair's path is not proven by the check's test: refused")
        return None, found
    return (found.path[:, :3].copy(), new), found


def gun_legs(
    plan: Plan,
    stage: GunStage,
    env: Environment | None = None,
    robot: Any = None,
    repair: PoseRepairParams | None = None,
    seed: int = 0,
    memo: dict[tuple[str, str, bytes], tuple[Any, str]] | None = None,
) -> Plan:
    """Step 3: every leg's TCP poses, proven clear (where the slerped grid path is not and
    ``env`` is given: after a retreat repair, then a pose-space repair with ``repair``, its
    generator seeded by ``(seed, leg index)``) or listed as unproven. A repaired leg is
    longer: the plan's length, times (``robot``: the
    :class:`~weldpath.robot.params.RobotParams`) and bound flags are updated, and it no
    longer claims optimality. ``memo`` keeps every leg's outcome (by its ends and waypoints)
    across calls of one run, so a re-sequenced route proves only its new legs."""
    repair = repair if repair is not None else PoseRepairParams()
    welds = np.array([j.position for j in plan.joints if j.id in stage.poses], dtype=np.float64)
    welds = welds.reshape(-1, 3)
    memo = {} if memo is None else memo
    legs = []
    unproven = []
    repaired = 0
    for k, leg in enumerate(plan.legs):
        key = (leg.from_id, leg.to_id, np.ascontiguousarray(leg.waypoints).tobytes())
        if key not in memo:
            memo[key] = _gun_leg(stage, env, leg, k, welds, repair, seed)
        out_leg, status = memo[key]
        legs.append(out_leg)
        if status == "unproven":
            unproven.append(k)
        repaired += status == "repaired"
    if unproven:
        log.warning(
            "%d of %d legs are not proven clear for the gun (listed in gun.unproven_legs)",
            len(unproven),
            len(plan.legs),
        )
    out = dataclasses.replace(plan, legs=tuple(legs), gun=_record(plan, stage, tuple(unproven)))
    if repaired:
        log.info("%d leg(s) repaired for the gun (retreat or pose-space repair)", repaired)
        out = _retotal(out, robot)
    return out


def _gun_leg(
    stage: GunStage,
    env: Environment | None,
    leg: Any,
    k: int,
    welds: np.ndarray,
    repair: PoseRepairParams,
    seed: int,
) -> tuple[Any, str]:
    """One leg of :func:`gun_legs` (the ``k``-th of the route): (the leg, ``"proven"``,
    ``"repaired"`` or ``"unproven"``)."""
    from weldpath.environment.gun_moves import check_tcp_path

    rows = _leg_rows(stage, leg.from_id, leg.to_id, leg.waypoints)
    res = check_tcp_path(stage.scene, rows, welds, stage.params, first_fault=True)
    fixed = None if res.ok or env is None else _retreat(stage, env, leg, welds)
    how = "gun-repair"
    if not res.ok and fixed is None and env is not None:
        rng = np.random.default_rng([seed, k])
        fixed, found = _pose_repair(stage, env, leg, welds, repair, rng)
        how = "gun-rrt"
        log.info(
            "leg %d (%s -> %s): pose-space repair %s (%s after %d iterations, %d nodes, "
            "%d path nodes of %d after shortcuts, %d distance queries, %.1f s)",
            k,
            leg.from_id,
            leg.to_id,
            "found a proven path" if fixed is not None else "found none",
            found.stopped,
            found.iterations,
            found.nodes,
            0 if found.path is None else len(found.path),
            found.raw_nodes,
            found.evaluations,
            found.seconds,
        )
    if res.ok:
        return dataclasses.replace(leg, tcp_poses=rows), "proven"
    if fixed is not None:
        wp, rows = fixed
        length = float(np.linalg.norm(np.diff(wp, axis=0), axis=1).sum())
        clear = env.checker.polyline_clearance(wp) if env is not None else None
        new = dataclasses.replace(
            leg,
            waypoints=wp,
            length=length,
            tcp_poses=rows,
            min_clearance=clear,
            planner=f"{leg.planner}+{how}",
        )
        return new, "repaired"
    f = res.faults[0] if res.faults else None
    log.warning(
        "leg %d (%s -> %s): the open gun is not proven clear along the TCP path%s",
        k,
        leg.from_id,
        leg.to_id,
        ""
        if f is None
        else f" ({f.part} {f.distance:.1f} mm from {f.obstacle}, needs {f.need:.1f} mm)",
    )
    return leg, "unproven"


def _retotal(plan: Plan, robot: Any) -> Plan:
    """``plan`` after legs changed: total, gap, optimality and times again."""
    total = float(sum(leg.length for leg in plan.legs))
    bound = plan.lower_bound
    gap = (total - bound) / bound if bound is not None and bound > 0 else None
    if robot is not None:
        from weldpath.robot.cycle_time import cycle_time, leg_times

        times = leg_times([leg.waypoints for leg in plan.legs], robot)
        legs = tuple(dataclasses.replace(leg, time_s=t) for leg, t in zip(plan.legs, times))
        plan = dataclasses.replace(plan, legs=legs)
        plan = dataclasses.replace(plan, cycle_time=cycle_time(plan, times, robot))
    optimal = (
        plan.optimal
        if plan.optimal is None
        else bool(
            plan.optimal and bound is not None and abs(total - bound) <= 1e-9 * max(1.0, total)
        )
    )
    return dataclasses.replace(plan, total_length=total, stated_gap=gap, optimal=optimal)


def weld_poses(plan: Plan, stage: GunStage) -> Plan:
    """``plan`` with the gun's chosen orientation at every weld in ``poses`` (position at the
    joint, tool z the electrode axis, within ``tilt_max`` of ``-normal``)."""
    from weldpath.inputs.gun.model import quaternion_of_matrix
    from weldpath.robot.poses import rotation_deg

    poses = []
    for pose in plan.poses:
        t = stage.poses.get(pose.id)
        if t is None:
            poses.append(pose)
            continue
        r = t[:3, :3]
        poses.append(
            dataclasses.replace(
                pose,
                quaternion=quaternion_of_matrix(r),
                rotation=rotation_deg(r[:, 0], r[:, 2]),
            )
        )
    return dataclasses.replace(plan, poses=tuple(poses))


def _record(plan: Plan, stage: GunStage, unproven: tuple[int, ...]) -> GunRecord:
    from weldpath.inputs.gun.files import gun_files

    a = stage.params
    welded = set(plan.sequence)
    g = stage.gun
    files = gun_files(g)
    mesh_hash = hashlib.sha256(files["gun.stl"]).hexdigest()
    toml_hash = hashlib.sha256(files["gun.toml"]).hexdigest()
    return GunRecord(
        name=g.name,
        mesh=FileRef("gun.stl", mesh_hash),
        toml=FileRef("gun.toml", toml_hash),
        tcp=np.concatenate([g.tcp_position, g.tcp_quaternion]),
        opening=float(g.opening),
        clearance=float(a.gun_clearance),
        tilt_max=float(a.tilt_max),
        approach=float(a.approach),
        exempt_radius=float(a.exempt_radius),
        rotations=int(a.rotations),
        tilt_rings=int(a.tilt_rings),
        tilt_directions=int(a.tilt_directions),
        welds=tuple(stage.welds[j.id] for j in plan.joints if j.id in welded),
        unproven_legs=unproven,
        gun=g,
        flip=bool(a.flip),
    )
