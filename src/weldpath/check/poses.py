"""Checks of every field an exporter reads: weld poses, approach points, times, the objective.

A robot program must never hold a target or a number that ``weldpath check`` did not verify
(docs/reliability.md). The exporters read ``poses`` (position, quaternion), the approach
points, the leg waypoints (checked by the leg rule), the leg times and the cycle time; these
checks hold each of them to what it must be:

* ``poses``: one per joint; the position is the joint's; the quaternion is a unit quaternion
  with ``w >= 0``; its tool z axis is ``-normal``; the normal is the joint's own (source
  ``joint``), the nearest mesh face's turned towards the virtual joint (``mesh``, re-derived
  from the meshes when they are loaded) or +Z (``default``); ``rotation`` is the turn of tool x
  from the documented zero axis;
* ``approach``: every approach point is ``position + D * normal`` with ``D`` the plan's
  ``parameters.approach`` (and no approach point without one);
* ``times``: leg times, the cycle time's parts finite and ``>= 0``, ``cycle_time.legs`` the sum
  of the legs' times and ``cycle_time.total`` the sum of its parts;
* ``objective``: ``total`` is the length (or the sum of the leg times), and its bound obeys the
  rules of the length's bound.
"""

from __future__ import annotations

import math
from typing import TypeGuard

import numpy as np

from weldpath.check.report import RTOL, CheckReport, close
from weldpath.model.plan import Plan

#: mm: positions and approach points must match to this
POS_TOL = 1e-6
#: tolerance of unit lengths and axis directions (quaternions are written with 17 digits)
UNIT_TOL = 1e-6
#: degrees: tolerance of the stated rotation about the tool axis
ANGLE_TOL = 1e-4


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(v) for v in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def check_poses(plan: Plan, triangles: np.ndarray | None, report: CheckReport) -> None:
    """Every weld pose is the one its joint and the documented rule give (module docstring);
    ``triangles``: the plan's meshes, to re-derive normals taken from the nearest face."""
    if not plan.poses:
        report.checked["poses"] = 0
        return
    from weldpath.robot.poses import nearest_normals, rotation_deg

    tilt_max = plan.gun.tilt_max if plan.gun is not None else 0.0
    # (with the gun's flip a weld may have its axis round +normal; the gun check refuses a
    # flipped weld in a plan made without flip)
    flipped = {w.id for w in plan.gun.welds if w.flipped} if plan.gun is not None else set()

    joints = {j.id: j for j in plan.joints}
    seen: set[str] = set()
    mesh_normals: dict[str, np.ndarray | None] = {}
    need_mesh = [p for p in plan.poses if p.normal_source == "mesh" and p.id in joints]
    if need_mesh and triangles is not None and len(triangles):
        with_virtual = [p for p in need_mesh if joints[p.id].virtual is not None]
        if with_virtual:
            found = nearest_normals(
                triangles,
                np.array([joints[p.id].position for p in with_virtual]),
                np.array([joints[p.id].virtual for p in with_virtual]),
            )
            mesh_normals = dict(zip((p.id for p in with_virtual), found))
    for pose in plan.poses:
        j = joints.get(pose.id)
        if j is None:
            report.fail("poses", f"pose of unknown joint {pose.id}", joint=pose.id)
            continue
        if pose.id in seen:
            report.fail("poses", f"joint {pose.id} has two poses", joint=pose.id)
            continue
        seen.add(pose.id)
        pos = np.asarray(pose.position, dtype=np.float64)
        q = np.asarray(pose.quaternion, dtype=np.float64)
        n = np.asarray(pose.normal, dtype=np.float64)
        if not (np.isfinite(pos).all() and np.isfinite(q).all() and np.isfinite(n).all()):
            report.fail("poses", f"joint {pose.id}: pose is not finite", joint=pose.id)
            continue
        off = float(np.linalg.norm(pos - j.position))
        if off > POS_TOL:
            report.fail(
                "poses",
                f"joint {pose.id}: the weld target is {off:.6g} mm from the joint",
                joint=pose.id,
                position=pos.tolist(),
            )
        if abs(float(np.linalg.norm(q)) - 1.0) > UNIT_TOL or q[0] < -UNIT_TOL:
            report.fail(
                "poses",
                f"joint {pose.id}: quaternion {q.tolist()} is not a unit quaternion with w >= 0",
                joint=pose.id,
            )
            continue
        if abs(float(np.linalg.norm(n)) - 1.0) > UNIT_TOL:
            report.fail("poses", f"joint {pose.id}: normal is not a unit vector", joint=pose.id)
            continue
        expected: np.ndarray | None = None
        if pose.normal_source == "joint":
            if j.normal is None:
                report.fail(
                    "poses", f"joint {pose.id}: normal_source 'joint' but it has none", joint=j.id
                )
                continue
            expected = np.asarray(j.normal, dtype=np.float64) / np.linalg.norm(j.normal)
        elif pose.normal_source == "default":
            expected = np.array([0.0, 0.0, 1.0])
        elif pose.normal_source == "mesh":
            expected = mesh_normals.get(pose.id)
            if expected is None and (triangles is None or not len(triangles)):
                report.warnings.append(
                    f"joint {pose.id}: its normal comes from the mesh, which was not loaded: "
                    "not re-derived"
                )
        else:
            report.fail(
                "poses",
                f"joint {pose.id}: unknown normal_source {pose.normal_source!r}",
                joint=pose.id,
            )
            continue
        if expected is not None and float(np.linalg.norm(n - expected)) > UNIT_TOL:
            report.fail(
                "poses",
                f"joint {pose.id}: normal {n.tolist()} is not its {pose.normal_source} normal "
                f"{expected.tolist()}",
                joint=pose.id,
            )
        r = _quat_matrix(q)
        side = -n if pose.id in flipped else n  # (the axis points along -side)
        if tilt_max > 0:  # with a gun the axis may tilt within tilt_max of -normal
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(-r[:, 2] @ side)))))
            bad_axis = tilt > tilt_max + 1e-6
        else:
            bad_axis = float(np.linalg.norm(r[:, 2] + side)) > UNIT_TOL
        if bad_axis:
            report.fail(
                "poses",
                f"joint {pose.id}: tool z axis {r[:, 2].tolist()} is not "
                f"{'+' if pose.id in flipped else '-'}normal (the electrode would not point "
                "into the sheet)",
                joint=pose.id,
            )
            continue
        turn = rotation_deg(r[:, 0], r[:, 2])
        if not (
            math.isfinite(pose.rotation)
            and abs((pose.rotation - turn + 180.0) % 360.0 - 180.0) <= ANGLE_TOL
        ):
            report.fail(
                "poses",
                f"joint {pose.id}: rotation {pose.rotation!r} deg, its quaternion turns "
                f"{turn:.6f} deg",
                joint=pose.id,
            )
    missing = [jid for jid in plan.sequence if jid not in seen]
    if missing:
        report.fail("poses", f"{len(missing)} welded joint(s) have no pose: {missing[:10]}")
    report.checked["poses"] = len(seen)


def check_approach_points(plan: Plan, report: CheckReport) -> None:
    """Every approach point is ``position + D * normal``, ``D`` the plan's approach distance
    (with a gun: the gun's pre-position at that weld)."""
    if plan.gun is not None:
        pre = {w.id: w.pre_pose[:3] for w in plan.gun.welds}
        for j in plan.joints:
            if j.id not in set(plan.sequence):
                continue
            if j.approach is None or j.id not in pre:
                report.fail("approach", f"joint {j.id}: no pre-position of the gun", joint=j.id)
            elif float(np.linalg.norm(np.asarray(j.approach) - pre[j.id])) > POS_TOL:
                report.fail(
                    "approach",
                    f"joint {j.id}: the approach point is not the gun's pre-position",
                    joint=j.id,
                )
        return
    params = plan.parameters if isinstance(plan.parameters, dict) else {}
    d = params.get("approach")
    with_approach = [j for j in plan.joints if j.approach is not None]
    if d is None:
        if with_approach:
            report.fail(
                "approach",
                f"{len(with_approach)} joint(s) have approach points but parameters.approach "
                "is null",
            )
        return
    if isinstance(d, bool) or not isinstance(d, int | float) or not math.isfinite(d) or d <= 0:
        report.fail("approach", f"parameters.approach must be a positive number, got {d!r}")
        return
    config = params.get("config")
    plan_cfg = config.get("plan") if isinstance(config, dict) else None
    if isinstance(plan_cfg, dict) and plan_cfg.get("approach") != d:
        report.fail(
            "approach",
            f"parameters.approach {d!r} differs from config.plan.approach "
            f"{plan_cfg.get('approach')!r}",
        )
    poses = {p.id: p for p in plan.poses}
    visited = set(plan.sequence)
    for j in plan.joints:
        if j.id not in visited:
            continue
        if j.approach is None:
            report.fail("approach", f"joint {j.id}: no approach point", joint=j.id)
            continue
        if j.id in poses:
            n = np.asarray(poses[j.id].normal, dtype=np.float64)
        elif j.normal is not None:
            n = np.asarray(j.normal, dtype=np.float64)
        else:
            continue  # (no pose to say which normal: the approach move check still holds it)
        want = np.asarray(j.position, dtype=np.float64) + float(d) * n / np.linalg.norm(n)
        off = float(np.linalg.norm(np.asarray(j.approach) - want))
        if not off <= POS_TOL * max(1.0, float(d)):
            report.fail(
                "approach",
                f"joint {j.id}: approach point is {off:.6g} mm from position + {d:g} mm x normal",
                joint=j.id,
            )


def _number(v: object) -> TypeGuard[float]:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v >= 0


def check_times(plan: Plan, report: CheckReport) -> None:
    """Leg times and the cycle time: finite, ``>= 0``, and adding up."""
    times = [leg.time_s for leg in plan.legs]
    if any(t is not None for t in times):
        for k, t in enumerate(times):
            if not _number(t):
                report.fail("times", f"time_s {t!r} is not a finite number >= 0", leg=k)
    c = plan.cycle_time
    if c is None:
        return
    parts = {"legs": c.legs, "approach": c.approach, "weld": c.weld, "gun": c.gun}
    bad = [k for k, v in {**parts, "total": c.total}.items() if not _number(v)]
    if bad:
        report.fail("times", f"cycle_time {', '.join(bad)} not finite numbers >= 0")
        return
    if not close(c.total, sum(parts.values())):
        report.fail(
            "times",
            f"cycle_time.total {c.total:g} s is not legs + approach + weld + gun "
            f"= {sum(parts.values()):g} s",
        )
    known = [float(t) for t in times if _number(t)]
    if len(known) == len(times) and not close(c.legs, sum(known)):
        report.fail(
            "times",
            f"cycle_time.legs {c.legs:g} s is not the sum of the legs' time_s {sum(known):g} s",
        )


def check_objective(plan: Plan, report: CheckReport) -> None:
    """The objective block: its total is what it names, its bound a bound."""
    o = plan.objective
    if o is None:
        return
    if o.name == "length":
        total, unit = plan.total_length, "mm"
    elif o.name == "time":
        known = [float(t) for t in (leg.time_s for leg in plan.legs) if _number(t)]
        if len(known) != len(plan.legs):
            report.fail("objective", "objective time without a time on every leg")
            return
        total, unit = sum(known), "s"
    else:
        report.fail("objective", f"unknown objective {o.name!r}")
        return
    if o.unit != unit:
        report.fail("objective", f"objective {o.name} must be in {unit}, not {o.unit!r}")
    if not (_number(o.total) and close(o.total, total)):
        report.fail("objective", f"objective total {o.total!r} {unit}, the plan gives {total:g}")
        return
    if o.lower_bound is not None:
        lb = o.lower_bound
        if not _number(lb) or lb > o.total * (1 + RTOL) + 1e-9:
            report.fail(
                "objective",
                f"objective lower bound {lb!r} {unit} is not in [0, total {o.total:g}]",
            )
            return
    if o.optimal and (o.lower_bound is None or not close(o.lower_bound, o.total)):
        report.fail("objective", "objective claims optimal but its bound does not meet its total")
    if o.name == "length" and o.lower_bound != plan.lower_bound:
        report.fail("objective", "the length objective's bound is not the plan's lower_bound")
