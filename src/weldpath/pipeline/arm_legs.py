"""The arm's joint-space legs (issue 16, step 4): every leg of a plan with a robot gets
``axes_path`` and ``motion_s``, or is listed in ``robot.unproven_legs``.

After :func:`weldpath.pipeline.arm.arm_poses` (every weld pose has its chosen ``axes``):

* **The TCP guide** of a leg: with a gun its ``tcp_poses`` (weld pose -> pre-position -> the
  path -> pre-position -> weld pose); with the point torch the weld pose, the leg's
  waypoints with the orientation slerped by arc length between the two weld poses (as the
  exported programs move, :mod:`weldpath.outputs.export.program`), and the next weld pose.
  The first and last TCP segments are the straight retract and approach.
* **The joint path** (:func:`weldpath.robot.motion.legs.plan_joint_leg`): IK along the guide,
  continuous with the from-weld's axes and ending on the to-weld's, proven segment by segment
  by the arm's collision scene; RRT-Connect where the guide fails, never in the approach and
  retract. A leg without a proven path is listed in ``robot.unproven_legs`` (and logged).
* **Times** (:func:`weldpath.robot.motion.timing.motion_time`): ``motion_s`` from the
  URDF's axis speeds and accelerations, the time-optimal motion along ``axes_path``
  (rest at every corner). ``statistics.arm.legs`` sums them into the arm's cycle time.

A leg to or from ``home`` has no weld axes at that end: the guide runs from its weld end to
``robot.home`` when the plan has one; else the first home leg's guide decides it (the joint
vector it arrives at, home's TCP position with the neighbouring weld's orientation), it is
recorded as ``robot.home``, and the other home leg plans to it.

Without the arm's collision scene (no ``weldpath.robot.collision``, or no workpiece) the legs
are checked against the joint limits only and ``statistics.arm.legs.collision_checked`` is
``false``: such paths are continuous and reachable, not proven clear.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import time
import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np

from weldpath.model.plan import HOME, Leg, Plan, PlanJoint, WeldPose
from weldpath.model.statistics import ArmLegStats
from weldpath.pipeline.arm import ArmStage
from weldpath.robot.motion.legs import ArmValidity, GunRule, JointLeg, LimitsOnly, plan_joint_leg
from weldpath.robot.motion.params import ArmLegParams
from weldpath.robot.motion.timing import axis_lower_bound, motion_time
from weldpath.robot.rotations import slerp
from weldpath.util.pool import forked_map

log = logging.getLogger(__name__)

#: why a leg has no joint path when its gun leg has no proven TCP path
GUN_UNPROVEN = "the gun's TCP path is not proven clear (gun.unproven_legs)"


def torch_rows(leg: Leg, a: WeldPose | None, b: WeldPose | None) -> np.ndarray:
    """TCP rows (k, 7) of a point-torch leg (module docstring); ``a``/``b`` ``None`` at home
    (home takes its neighbour's orientation)."""
    first, last = a or b, b or a
    assert first is not None and last is not None, "a leg between two homes"
    qa, qb = first.quaternion, last.quaternion
    wp = np.asarray(leg.waypoints, dtype=np.float64).reshape(-1, 3)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(wp, axis=0), axis=1))])
    s = s / s[-1] if s[-1] > 0 else np.zeros(len(wp))
    rows = []
    if a is not None:
        rows.append(np.concatenate([a.position, a.quaternion]))
    rows += [np.concatenate([x, slerp(qa, qb, float(t))]) for x, t in zip(wp, s)]
    if b is not None:
        rows.append(np.concatenate([b.position, b.quaternion]))
    return np.array(rows)


def torch_near(joints: Sequence[PlanJoint], exempt: float) -> float:
    """The point torch's zone radius for a leg between ``joints`` (its welds): the farthest
    of their approach points or virtual joints (where the leg starts and ends: the straight
    retract and approach run from the weld there) from its weld, plus the torch's
    ``exempt`` ball; within it the torch may touch the part with that ball round the weld cut
    out (``weldpath check`` derives the same from the plan's joints)."""
    far = 0.0
    for j in joints:
        end = j.stop
        if end is not None:
            far = max(far, float(np.linalg.norm(np.asarray(end) - np.asarray(j.position))))
    return far + float(exempt)


def leg_rng(seed: int, leg: Leg) -> np.random.Generator:
    """The generator of one leg: from the plan seed and the leg's end ids (independent of
    the other legs and of the order they are planned in)."""
    key = zlib.crc32(f"{leg.from_id}\x00{leg.to_id}".encode())
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, key])


def arm_legs(
    plan: Plan,
    stage: ArmStage,
    seed: int,
    scene: ArmValidity | None = None,
    params: ArmLegParams | None = None,
    robot: Any = None,
) -> Plan:
    """``plan`` with every leg's ``axes_path`` and ``motion_s`` (module docstring), the
    unproven ones in ``robot.unproven_legs``, and ``statistics.arm.legs`` (``robot``: the
    :class:`~weldpath.robot.params.RobotParams` whose weld and gun times the arm's cycle
    time adds)."""
    p = params or stage.params.legs
    model = stage.kin.model
    checked = bool(getattr(scene, "collision", scene is not None))
    validity: ArmValidity = scene if scene is not None else LimitsOnly(model.lower, model.upper)
    poses = {q.id: q for q in plan.poses if q.axes is not None}
    joints = {j.id: j for j in plan.joints}
    # with a route home (a TCP point: the route's home legs) the arm's joint home is its
    # joint vector there, decided by the first home leg; else the robot's configured home
    home = plan.robot.home if plan.robot is not None and plan.home is None else None
    home = None if home is None else np.asarray(home, dtype=np.float64)
    legs, unproven = [], []
    guided = planned = 0
    rrt_iterations, rrt_seconds = [], []
    t0 = time.perf_counter()

    def plan_one(k: int) -> tuple[JointLeg | None, str | None]:
        """Leg ``k``'s joint path (``None`` and the reason when it has none to look for)."""
        leg = plan.legs[k]
        a, b = poses.get(leg.from_id), poses.get(leg.to_id)
        if (a is None and leg.from_id != HOME) or (b is None and leg.to_id != HOME):
            return None, "a weld of the leg has no arm axes"
        if plan.gun is not None and leg.tcp_poses is None:
            return None, GUN_UNPROVEN
        rows = leg.tcp_poses if leg.tcp_poses is not None else torch_rows(leg, a, b)
        rule = validity
        if isinstance(validity, GunRule):
            ends = [x.position for x in (a, b) if x is not None]
            near = None
            if plan.gun is None and getattr(validity.scene, "torch", False):
                ids = [j for j in (leg.from_id, leg.to_id) if j in joints]
                near = torch_near([joints[j] for j in ids], validity.scene.params.torch_exempt)
            rule = validity.for_leg(np.array(ends, dtype=np.float64).reshape(-1, 3), near)
        res = plan_joint_leg(
            stage.kin,
            stage.placement,
            rows,
            (a is not None, b is not None),
            _axes(a, home),
            _axes(b, home),
            rule,
            leg_rng(seed, leg),
            p,
        )
        return res, res.reason

    # a route home decides the arm's joint home on its first leg: that one first, the others
    # (independent, each seeded by its own leg) in parallel
    first = [0] if home is None and plan.legs and HOME in (plan.legs[0].from_id,
                                                            plan.legs[0].to_id) else []  # fmt: skip
    found: dict[int, tuple[JointLeg | None, str | None]] = {}
    for k in first:
        found[k] = plan_one(k)
        res = found[k][0]
        if res is not None and res.path is not None:
            leg = plan.legs[k]
            home = np.degrees(res.path[0] if leg.from_id == HOME else res.path[-1])
    rest = [k for k in range(len(plan.legs)) if k not in found]
    workers = p.workers or os.cpu_count() or 1
    found.update(zip(rest, forked_map(plan_one, rest, workers)))
    if home is None:  # (a route that only ends at home: its last leg decides it)
        for k in rest:
            res, leg = found[k][0], plan.legs[k]
            if res is not None and res.path is not None and HOME in (leg.from_id, leg.to_id):
                home = np.degrees(res.path[0] if leg.from_id == HOME else res.path[-1])
                break
    for k, leg in enumerate(plan.legs):
        a, b = poses.get(leg.from_id), poses.get(leg.to_id)
        res, reason = found[k]
        out = None
        if res is not None:
            if res.rrt is not None:
                rrt_iterations.append(res.rrt.iterations)
                rrt_seconds.append(res.rrt.seconds)
            if res.path is not None:
                out = res.path
                guided += res.guided
                planned += not res.guided
        if out is None:
            log.warning("leg %d (%s -> %s): no joint path for the arm: %s", k, leg.from_id,
                        leg.to_id, reason)  # fmt: skip
            unproven.append(k)
            legs.append(dataclasses.replace(leg, axes_path=None, motion_s=None))
            continue
        t = motion_time(out, model.velocity, model.acceleration, p.ramp_s, model.jerk).total
        deg = np.degrees(out)
        for row, pose, jid in ((0, a, leg.from_id), (-1, b, leg.to_id)):  # to the last bit
            if pose is not None and pose.axes is not None:
                deg[row] = pose.axes
            elif jid == HOME and home is not None:
                deg[row] = home
        legs.append(dataclasses.replace(leg, axes_path=deg, motion_s=t))
    seconds = time.perf_counter() - t0
    motion = float(sum(leg.motion_s or 0.0 for leg in legs))
    welded = sum(1 for jid in plan.sequence if jid in poses)
    weld_s = welded * (robot.weld + robot.gun_close + robot.gun_open) if robot is not None else 0.0
    stats = ArmLegStats(
        guided=guided,
        rrt=planned,
        unproven=len(unproven),
        collision_checked=checked,
        planner=p.planner,
        seconds=seconds,
        rrt_iterations_median=float(np.median(rrt_iterations)) if rrt_iterations else 0.0,
        rrt_seconds_total=float(sum(rrt_seconds)),
        motion_s=motion,
        cycle_time_s=None if unproven else motion + weld_s,
    )
    if not checked:
        log.warning(
            "arm %s: joint-space legs checked against the joint limits only (no arm collision "
            "scene): continuous and reachable, not proven collision-free",
            model.name,
        )
    log.info(
        "arm %s: %d legs guided, %d with RRT-Connect, %d unproven; motion %.2f s (%.1f s)",
        model.name,
        guided,
        planned,
        len(unproven),
        motion,
        seconds,
    )
    arm = plan.statistics.arm
    statistics = plan.statistics
    if arm is not None:
        statistics = dataclasses.replace(statistics, arm=dataclasses.replace(arm, legs=stats))
    record = plan.robot
    if record is not None:
        record = dataclasses.replace(record, unproven_legs=tuple(unproven), home=home)
    return dataclasses.replace(
        plan,
        legs=tuple(legs),
        robot=record,
        statistics=statistics,
    )


def _axes(pose: WeldPose | None, home: np.ndarray | None) -> np.ndarray | None:
    if pose is not None and pose.axes is not None:
        return np.radians(np.asarray(pose.axes, dtype=np.float64))
    return None if home is None else np.radians(np.asarray(home, dtype=np.float64))


def legs_validity(stage: ArmStage, workpiece: Any, gun: Any = None) -> GunRule | None:
    """The legs' collision rule: the stage's scene (built by
    :func:`weldpath.pipeline.arm.arm_scene` if the reach did not, against the gun stage's
    workpiece with the gun on the flange when ``gun``, a
    :class:`~weldpath.pipeline.gun.GunStage`, is given) under :class:`GunRule`; ``None``
    without a workpiece, with ``check_collisions`` off, or without coal (logged)."""
    from weldpath.errors import MissingDependencyError
    from weldpath.pipeline.arm import arm_scene as build_scene
    from weldpath.robot.collision import GunZones

    if workpiece is None and stage.scene is None:
        return None
    try:
        if gun is None:
            scene = build_scene(stage, workpiece)
        else:
            scene = build_scene(stage, gun.scene, gun.gun, gun.params.gun_clearance)
    except MissingDependencyError as exc:
        log.warning("no arm collision scene: %s", exc)
        return None
    if scene is None:
        return None
    if gun is None:
        if not getattr(scene, "torch", False):
            return GunRule(scene)
        # the point torch's body: zones round the leg's welds, their radius set per leg
        exempt = scene.params.torch_exempt
        return GunRule(scene, GunZones(stage.placement.tool, np.zeros((0, 3)), exempt, exempt))
    g = gun.params
    welds = np.array([t[:3, 3] for t in gun.poses.values()], dtype=np.float64).reshape(-1, 3)
    tool = stage.placement.tool
    return GunRule(scene, GunZones(tool, welds, g.approach + g.exempt_radius, g.exempt_radius))


def arm_time_matrix(stage: ArmStage, ids: Sequence[str]) -> np.ndarray:
    """(n, n) seconds no arm motion between two route points can beat: over every pair of
    the two welds' usable joint vectors (``stage.reaches``), the least
    :func:`~weldpath.robot.motion.timing.axis_lower_bound` (each axis alone, rest to rest, at
    its limits). Home, or a point without reach, has no axes yet: 0 to it (still a bound).
    ``--objective time`` with a robot sequences on this matrix."""
    model = stage.kin.model
    ramp = stage.params.legs.ramp_s
    qs = [stage.reaches[j].q if j in stage.reaches else np.zeros((0, 6)) for j in ids]
    counts = np.array([len(q) for q in qs])
    n = len(ids)
    out = np.zeros((n, n))
    has = np.flatnonzero(counts > 0)
    if len(has) < 2:
        return out
    allq = np.concatenate([qs[j] for j in has])
    starts = np.concatenate([[0], np.cumsum(counts[has])[:-1]])
    for i in has:
        t = axis_lower_bound(qs[i][:, None, :], allq[None, :, :], model.velocity,
                             model.acceleration, ramp).min(axis=0)  # fmt: skip
        out[i, has] = np.minimum.reduceat(t, starts)
    out = np.minimum(out, out.T)
    np.fill_diagonal(out, 0.0)
    return out
