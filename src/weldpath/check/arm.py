"""The robot arm of a plan, checked from its URDF alone (docs/plan-format.md, ``robot``).

* the URDF beside the plan against its sha256, loaded with the recorded base and flange links;
* for every welded joint, its stored ``axes``: forward kinematics from the URDF, with the
  recorded ``base`` and ``tool``, gives the weld pose of ``poses[]`` (0.01 mm, 0.01 degree);
* every axis inside the URDF's joint limits, and the recorded ``home`` too;
* the stored ``configuration`` equals the labels of the axes
  (:func:`weldpath.robot.configuration.arm_labels`);
* with a gun, ``tool`` is ``gun_mount`` times the gun's TCP;
* every joint listed as ``out of reach`` or ``joint limits`` re-derived: its candidate poses
  (the point torch: the whole turn, ``rotations`` steps; a gun: every clear orientation of the
  gun's search, proven clear again) are solved again, and one the arm serves under the
  recorded margin and singularity rule is a failure, as is a reason other than the one found;
* **arm collisions** (with the workpiece meshes; the rule from the plan's ``[arm]``
  parameters, docs/robot-arm.md "Arm collisions"): at every weld's stored ``axes`` the arm
  links keep ``arm_clearance`` from the part and the checked pairs of bodies
  ``self_clearance`` from each other (the gun at the weld is the gun check's); every joint
  listed as ``arm collides`` re-derived: its candidates' arm poses inside the limits are
  solved again and a sample of up to :data:`COLLIDES_SAMPLE` of them must all collide;
* **axes paths** (:func:`check_axes_path`): every leg's ``axes_path`` inside the limits, its
  first row the from-weld's ``axes`` and its last the to-weld's (0.01 degree), and every
  segment proven clear for the arm and the gun by this module's own sampling loop (at most
  ``max_step_deg`` per axis apart, conservative advancement between samples with its own
  displacement bounds, halving where not proven, the midpoint measured for the groups not
  yet proven over the stretch only; distances exact wherever a body comes
  within its need + one step's displacement + 10 mm, a lower bound farther out); in a plan
  made with joint-space legs (:func:`has_joint_legs`) a leg without ``axes_path`` must be
  listed in ``robot.unproven_legs``.

The collision geometry is :class:`weldpath.robot.collision.ArmScene`'s, built here from the
plan's own files (the URDF and meshes beside the plan, the workpiece meshes, ``gun.stl``).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from weldpath.check.report import CheckReport
from weldpath.errors import WeldpathError
from weldpath.model.plan import (
    REASON_ARM_COLLIDES,
    REASON_JOINT_LIMITS,
    REASON_OUT_OF_REACH,
    Leg,
    Plan,
)

#: tolerances of the FK check: position mm, orientation degrees
POSITION_TOL = 0.01
ANGLE_TOL = 0.01
ARM_REASONS = (REASON_OUT_OF_REACH, REASON_JOINT_LIMITS)
#: joint vectors per ``arm collides`` weld the check re-tests (evenly over its solutions)
COLLIDES_SAMPLE = 48
#: degrees: an axes path's ends against the welds' axes
PATH_END_TOL = 0.01
#: mm of largest displacement at which the path check's halving stops
MIN_STRETCH = 1e-3
#: mm beyond need + one step's displacement within which the path check measures exactly
LOOK = 10.0


def frame_matrix(row: np.ndarray) -> np.ndarray:
    """4 x 4 of ``[x, y, z, qw, qx, qy, qz]``."""
    from weldpath.inputs.gun.model import matrix_of_quaternion

    t = np.eye(4)
    q = np.asarray(row[3:], dtype=np.float64)
    t[:3, :3] = matrix_of_quaternion(q / np.linalg.norm(q))
    t[:3, 3] = row[:3]
    return t


def load_plan_robot(plan: Plan, report: CheckReport) -> Any:
    """The plan's robot model from its URDF after the sha256 (``None`` with a failure)."""
    r = plan.robot
    assert r is not None
    p = Path(r.urdf.path)
    if not p.is_file():
        report.fail("robot", f"robot URDF {r.urdf.path} not found: the arm cannot be checked")
        return None
    digest = hashlib.sha256(p.read_bytes()).hexdigest()
    if digest != r.urdf.sha256:
        report.fail(
            "robot",
            f"robot URDF {p.name} has sha256 {digest[:12]}..., the plan was made with "
            f"{r.urdf.sha256[:12]}...: another robot",
        )
        return None
    from weldpath.inputs.robot import load_robot

    try:
        return load_robot(p, flange=r.flange, base_link=r.base_link)
    except WeldpathError as exc:
        report.fail("robot", f"cannot load the robot: {exc}")
        return None


def check_arm(plan: Plan, triangles: np.ndarray | None, report: CheckReport) -> None:
    """Every check of the module docstring (for a plan without a robot: no ``axes``)."""
    r = plan.robot
    if r is None:
        if any(p.axes is not None for p in plan.poses):
            report.fail("robot", "poses carry axes but the plan names no robot")
        return
    model = load_plan_robot(plan, report)
    if model is None:
        return
    base, tool = frame_matrix(r.base), frame_matrix(r.tool)
    if plan.gun is not None:
        if r.gun_mount is None:
            report.fail("robot", "the plan has a gun but robot.gun_mount is missing")
        else:
            tcp = frame_matrix(plan.gun.tcp)
            err = np.abs(frame_matrix(r.gun_mount) @ tcp - tool).max()
            if err > 1e-6:
                report.fail("robot", f"robot.tool is not gun_mount x the gun's TCP ({err:.3g})")
    _axes(plan, model, base, tool, report)
    _home(plan, model, report)
    _unreachable(plan, model, base, tool, triangles, report)
    scene = arm_scene(plan, model, triangles, report)
    if scene is not None:
        _clear_at_welds(plan, scene, report)
        _collides_rederived(plan, model, base, tool, triangles, scene, report)
    elif any(u.reason == REASON_ARM_COLLIDES for u in plan.unreachable):
        report.warnings.append("'arm collides' not re-derived: no workpiece meshes")
    check_axes_path(plan, triangles, report, model=model, scene=scene)


def collision_rule(plan: Plan) -> dict[str, Any]:
    """The arm's collision rule the plan was made with: ``check_collisions``,
    ``arm_clearance``, ``self_clearance``, ``max_step_deg``, ``acm_samples`` from the plan's
    ``parameters.config.arm`` (defaults of :class:`~weldpath.robot.collision.ArmCollisionParams`
    where absent)."""
    from weldpath.robot.collision import ArmCollisionParams

    d = ArmCollisionParams()
    out: dict[str, Any] = {
        "check_collisions": True,
        "arm_clearance": d.arm_clearance,
        "self_clearance": d.self_clearance,
        "max_step_deg": d.max_step_deg,
        "acm_samples": d.acm_samples,
        "torch_radius": d.torch_radius,
        "torch_taper": d.torch_taper,
        "torch_exempt": d.torch_exempt,
        "torch_clearance": d.torch_clearance,
    }
    config = plan.parameters.get("config") if isinstance(plan.parameters, dict) else None
    arm = config.get("arm") if isinstance(config, dict) else None
    if isinstance(arm, dict):
        for k in out:
            v = arm.get(k)
            if isinstance(v, bool) == isinstance(out[k], bool) and isinstance(v, int | float):
                out[k] = v
    return out


def arm_scene(plan: Plan, model: Any, triangles: np.ndarray | None, report: CheckReport) -> Any:
    """The arm's collision scene from the plan's files (``None`` without meshes or coal)."""
    if triangles is None:
        return None
    try:
        from weldpath.robot.collision import ArmCollisionParams, ArmScene
    except ImportError:  # pragma: no cover - coal is a dependency
        return None
    r = plan.robot
    assert r is not None
    rule = collision_rule(plan)
    gun_tri, mount, gun_clearance = None, None, 5.0
    if plan.gun is not None:
        from weldpath.check.gun import load_plan_gun

        gun = load_plan_gun(plan, report)
        if gun is None or r.gun_mount is None:
            return None
        gun_tri, mount = gun.triangles, frame_matrix(r.gun_mount)
        gun_clearance = plan.gun.clearance
    params = ArmCollisionParams(
        arm_clearance=float(rule["arm_clearance"]),
        self_clearance=float(rule["self_clearance"]),
        max_step_deg=float(rule["max_step_deg"]),
        gun_clearance=float(gun_clearance),
        acm_samples=int(rule["acm_samples"]),
        torch_radius=float(rule["torch_radius"]),
        torch_taper=float(rule["torch_taper"]),
        torch_exempt=float(rule["torch_exempt"]),
        torch_clearance=float(rule["torch_clearance"]),
    )
    # the point torch (no gun): its body rebuilt from the plan's robot.tool
    torch = frame_matrix(r.tool) if plan.gun is None else None
    try:
        return ArmScene.build(
            model,
            frame_matrix(r.base),
            np.asarray(triangles),
            gun_tri,
            mount,
            params,
            torch_tool=torch,
        )
    except WeldpathError as exc:
        report.fail("robot", f"cannot build the arm's collision scene: {exc}")
        return None


def _clear_at_welds(plan: Plan, scene: Any, report: CheckReport) -> None:
    """The arm links clear at every stored ``axes`` (the gun exempt: the gun check's)."""
    if not collision_rule(plan)["check_collisions"]:
        report.warnings.append("arm collisions at the welds not checked: check_collisions off")
        return
    from weldpath.environment import rules

    poses = [p for p in plan.poses if p.axes is not None and p.id in set(plan.sequence)]
    if not poses:
        report.checked["robot_arm_clear"] = 0
        return
    q = np.radians(np.array([p.axes for p in poses], dtype=np.float64))
    d = scene.distances(q)
    p = scene.params
    arm_need, self_need = rules.arm_needs(p.arm_clearance, p.self_clearance)
    for i, pose in enumerate(poses):
        if d.arm[i] < arm_need - rules.TOL:
            report.fail(
                "robot",
                f"joint {pose.id}: the arm comes {d.arm[i]:.3f} mm from the part at its axes "
                f"({d.nearest(i)}; needs {arm_need:g} mm)",
                joint=pose.id,
                distance=float(d.arm[i]),
            )
        if d.self_distance[i] < self_need - rules.TOL:
            u, v = (scene.bodies[int(k)] for k in d.self_pair[i])
            report.fail(
                "robot",
                f"joint {pose.id}: {u} and {v} come {d.self_distance[i]:.3f} mm from each "
                f"other at its axes (needs {self_need:g} mm)",
                joint=pose.id,
                distance=float(d.self_distance[i]),
            )
    if getattr(scene, "torch", False):  # the point torch at its welds, tip on the weld
        for i in np.flatnonzero(scene.torch_hits_at_weld(q)).tolist():
            report.fail(
                "robot",
                f"joint {poses[i].id}: the torch touches the part at its axes (outside the "
                f"{p.torch_exempt:g} mm exempt ball round the weld)",
                joint=poses[i].id,
            )
    report.checked["robot_arm_clear"] = len(poses)


def _collides_rederived(
    plan: Plan,
    model: Any,
    base: np.ndarray,
    tool: np.ndarray,
    triangles: np.ndarray | None,
    scene: Any,
    report: CheckReport,
) -> None:
    """Every ``arm collides`` weld: arm poses inside the limits exist, and a sample of them
    all collide."""
    from weldpath.robot.kinematics import ArmKinematics
    from weldpath.robot.reach import Placement, ReachParams, reach_at_welds

    r = plan.robot
    assert r is not None
    listed = [u for u in plan.unreachable if u.reason == REASON_ARM_COLLIDES]
    done = 0
    kin = ArmKinematics(model)
    rule = ReachParams(margin=r.margin, singular=r.singular, keep=0)
    gun_scene: dict[str, Any] = {}
    for u in listed:
        cands = _candidates(plan, u.id, triangles, report, gun_scene)
        if cands is None or not len(cands):
            report.warnings.append(f"joint {u.id}: 'arm collides' not re-derived (no candidates)")
            continue
        done += 1
        found = reach_at_welds(kin, Placement(base, tool), [cands], rule)[0]
        if found.reason is not None:
            report.fail(
                "unreachable",
                f"joint {u.id} is listed as {u.reason!r}, but the reason is {found.reason!r}",
                joint=u.id,
            )
            continue
        k = np.unique(np.linspace(0, len(found.q) - 1, COLLIDES_SAMPLE).round().astype(int))
        ok = scene.clear(found.q[k], gun_exempt=True)
        if ok.any():
            axes = np.degrees(found.q[k[int(np.argmax(ok))]]).round(3).tolist()
            report.fail(
                "unreachable",
                f"joint {u.id} is listed as {u.reason!r}, but {int(ok.sum())} of "
                f"{len(k)} sampled arm poses are clear (e.g. axes {axes})",
                joint=u.id,
            )
    report.checked["robot_arm_collides_rederived"] = done


def _home(plan: Plan, model: Any, report: CheckReport) -> None:
    """The recorded joint-space home (if any) inside the URDF's joint limits."""
    assert plan.robot is not None
    if plan.robot.home is None:
        return
    q = np.radians(np.asarray(plan.robot.home, dtype=np.float64))
    report.checked["robot_home"] = 1
    if not bool(model.within_limits(q, -1e-9)):
        out = [
            f"{model.joint_names[i]} {math.degrees(q[i]):.3f}"
            for i in range(len(q))
            if not model.lower[i] - 1e-9 <= q[i] <= model.upper[i] + 1e-9
        ]
        report.fail("robot", "robot.home is outside the joint limits: " + ", ".join(out))


def _axes(plan: Plan, model: Any, base: np.ndarray, tool: np.ndarray, report: CheckReport) -> None:
    from weldpath.inputs.gun.model import matrix_of_quaternion
    from weldpath.robot.configuration import arm_labels

    welded = set(plan.sequence)
    done = 0
    for pose in plan.poses:
        if pose.axes is None:
            if pose.id in welded:
                report.fail("robot", f"joint {pose.id}: welded but its pose has no axes")
            continue
        q = np.radians(np.asarray(pose.axes, dtype=np.float64))
        done += 1
        t = base @ model.fk(q) @ tool
        dist = float(np.linalg.norm(t[:3, 3] - pose.position))
        want = matrix_of_quaternion(np.asarray(pose.quaternion, dtype=np.float64))
        cos = (np.trace(want.T @ t[:3, :3]) - 1.0) / 2.0
        angle = math.degrees(math.acos(min(1.0, max(-1.0, float(cos)))))
        if dist > POSITION_TOL or angle > ANGLE_TOL:
            report.fail(
                "robot",
                f"joint {pose.id}: the axes put the TCP {dist:.4f} mm and {angle:.4f} deg "
                "from the weld pose",
                joint=pose.id,
                distance=dist,
                angle=angle,
            )
        lo, hi = model.lower, model.upper
        for k in np.flatnonzero((q < lo - 1e-9) | (q > hi + 1e-9)):
            report.fail(
                "robot",
                f"joint {pose.id}: axis {k + 1} at {pose.axes[k]:.3f} deg is beyond its "
                f"limits [{math.degrees(lo[k]):.1f}, {math.degrees(hi[k]):.1f}]",
                joint=pose.id,
                axis=int(k + 1),
            )
        labels = arm_labels(model, q)[0].as_dict()
        if pose.configuration != labels:
            report.fail(
                "robot",
                f"joint {pose.id}: configuration {pose.configuration} is not the axes' {labels}",
                joint=pose.id,
            )
    report.checked["robot_axes"] = done


def _candidates(
    plan: Plan,
    jid: str,
    triangles: np.ndarray | None,
    report: CheckReport,
    gun_scene: dict[str, Any],
) -> np.ndarray | None:
    """The candidate TCP poses of an arm-unreachable joint (module docstring);
    ``gun_scene`` keeps the plan's gun scene (:func:`weldpath.check.gun.plan_gun_scene`)
    from the first joint that needs it to the last."""
    from weldpath.robot.candidates import torch_candidates

    r = plan.robot
    assert r is not None
    joint = next(j for j in plan.joints if j.id == jid)
    if joint.normal is None:  # (the planner's side of the sheet is not in the plan)
        return None
    if plan.gun is None:
        n = np.asarray(joint.normal, dtype=np.float64)
        n = n / np.linalg.norm(n)
        return torch_candidates(np.asarray(joint.position, dtype=np.float64), n, r.rotations)
    if triangles is None:
        return None
    from weldpath.check.gun import plan_gun_scene
    from weldpath.environment.gun_access import search_weld, verify_weld_pose

    if "found" not in gun_scene:
        gun_scene["found"] = plan_gun_scene(plan, triangles, report)
    if gun_scene["found"] is None:
        return None
    gun, scene, params = gun_scene["found"]
    n = np.asarray(joint.normal, dtype=np.float64) / np.linalg.norm(joint.normal)
    w = search_weld(scene, np.asarray(joint.position, dtype=np.float64), n, params)
    poses = w.poses()[w.clear]
    keep = [
        k
        for k, t in enumerate(poses)
        if verify_weld_pose(scene, gun, t, np.asarray(joint.position), params).clear
    ]
    return poses[keep]


def _unreachable(
    plan: Plan,
    model: Any,
    base: np.ndarray,
    tool: np.ndarray,
    triangles: np.ndarray | None,
    report: CheckReport,
) -> None:
    from weldpath.robot.kinematics import ArmKinematics
    from weldpath.robot.reach import Placement, ReachParams, reach_at_welds

    r = plan.robot
    assert r is not None
    listed = [u for u in plan.unreachable if u.reason in ARM_REASONS]
    if not listed:
        report.checked["robot_unreachable_rederived"] = 0
        return
    kin = ArmKinematics(model)
    rule = ReachParams(margin=r.margin, singular=r.singular, keep=1)
    done = 0
    gun_scene: dict[str, Any] = {}
    for u in listed:
        cands = _candidates(plan, u.id, triangles, report, gun_scene)
        if cands is None:
            report.warnings.append(
                f"joint {u.id}: {u.reason!r} not re-derived (no meshes, or no normal: the "
                "planner's side of the sheet is not in the plan)"
            )
            continue
        done += 1
        if not len(cands):
            continue  # (a gun clear nowhere: the gun's own reason would be right; not ours)
        found = reach_at_welds(kin, Placement(base, tool), [cands], rule)[0]
        if found.reason is None:
            report.fail(
                "unreachable",
                f"joint {u.id} is listed as {u.reason!r}, but the arm serves "
                f"{len(np.unique(found.candidate))} of its {len(cands)} candidate poses",
                joint=u.id,
            )
        elif found.reason != u.reason:
            report.fail(
                "unreachable",
                f"joint {u.id} is listed as {u.reason!r}, but the reason is {found.reason!r}",
                joint=u.id,
            )
    report.checked["robot_unreachable_rederived"] = done


# -- axes paths -------------------------------------------------------------------------------


def check_axes_path(
    plan: Plan,
    triangles: np.ndarray | None,
    report: CheckReport,
    *,
    model: Any = None,
    scene: Any = None,
) -> None:
    """Every leg's ``axes_path`` (module docstring). A plan made with joint-space legs
    (:func:`has_joint_legs`) must give every leg a path or list it unproven; plans made
    before (none of those marks) carry no paths, and nothing is required of them."""
    r = plan.robot
    if r is None:
        if any(leg.axes_path is not None for leg in plan.legs):
            report.fail("robot", "legs carry axes_path but the plan names no robot")
        return
    if model is None:
        model = load_plan_robot(plan, report)
        if model is None:
            return
    if scene is None and triangles is not None:
        scene = arm_scene(plan, model, triangles, report)
    axes = {p.id: p.axes for p in plan.poses if p.axes is not None}
    if r.home is not None:
        axes["home"] = np.asarray(r.home, dtype=np.float64)
    unproven = set(r.unproven_legs)
    joint_legs = has_joint_legs(plan)
    for k in sorted(unproven):
        if not 0 <= k < len(plan.legs):
            report.fail("robot", f"robot.unproven_legs names leg {k}, the plan has no such leg")
    done = proven = 0
    for k, leg in enumerate(plan.legs):
        if leg.axes_path is None:
            if joint_legs and k not in unproven:
                report.fail(
                    "robot",
                    f"leg {k} ({leg.from_id} -> {leg.to_id}) has no axes_path and is not in "
                    "robot.unproven_legs",
                    leg=k,
                )
            continue
        done += 1
        rows = np.asarray(leg.axes_path, dtype=np.float64)
        if not _path_shape_ok(k, leg, rows, model, axes, report):
            continue
        if scene is None:
            continue
        proven += _path_clear(plan, k, leg, np.radians(rows), scene, report)
    if done and scene is None:
        report.warnings.append("axes paths not checked for collisions: no workpiece meshes")
    report.checked["robot_axes_paths"] = done
    report.checked["robot_axes_paths_proven"] = proven


def has_joint_legs(plan: Plan) -> bool:
    """Whether the plan was made with the arm's joint-space legs: it has ``robot.home``, a
    leg with ``axes_path``, an unproven leg, or ``statistics.arm.legs``."""
    r = plan.robot
    if r is None:
        return False
    arm = plan.statistics.arm
    return (
        r.home is not None
        or bool(r.unproven_legs)
        or any(leg.axes_path is not None for leg in plan.legs)
        or (arm is not None and arm.legs is not None)
    )


def _path_shape_ok(
    k: int,
    leg: Leg,
    rows: np.ndarray,
    model: Any,
    axes: Mapping[str, np.ndarray | None],
    report: CheckReport,
) -> bool:
    """Rows (k >= 2, 6), finite, inside the limits, from the from-weld's axes to the
    to-weld's."""
    where = f"leg {k} ({leg.from_id} -> {leg.to_id})"
    if rows.ndim != 2 or rows.shape[1] != 6 or len(rows) < 2 or not np.isfinite(rows).all():
        report.fail("robot", f"{where}: axes_path must be at least 2 finite 6-vectors", leg=k)
        return False
    ok = True
    lo, hi = np.degrees(model.lower), np.degrees(model.upper)
    bad = np.argwhere((rows < lo - 1e-7) | (rows > hi + 1e-7))
    for i, j in bad[:3]:
        report.fail(
            "robot",
            f"{where}: axes_path row {i} axis {j + 1} at {rows[i, j]:.3f} deg is beyond its "
            f"limits [{lo[j]:.1f}, {hi[j]:.1f}]",
            leg=k,
            row=int(i),
            axis=int(j + 1),
        )
        ok = False
    for end, jid, row in (("first", leg.from_id, rows[0]), ("last", leg.to_id, rows[-1])):
        want = axes.get(jid)
        if want is None:
            report.fail("robot", f"{where}: {jid} has no axes to start or end the path at", leg=k)
            ok = False
            continue
        err = float(np.abs(row - np.asarray(want)).max())
        if err > PATH_END_TOL:
            report.fail(
                "robot",
                f"{where}: the axes_path's {end} row is {err:.4f} deg from {jid}'s axes",
                leg=k,
                error=err,
            )
            ok = False
    return ok


class _PathProbe:
    """The check's own evaluation of the arm rule and the gun rule along one leg: per
    sample the least link-to-part distance, the least self distance and the gun's distance
    (to the part with a weld's exempt ball cut out while the TCP is near that weld), each
    with what it must keep."""

    def __init__(self, plan: Plan, leg: Leg, scene: Any) -> None:
        from weldpath.environment import rules
        from weldpath.robot.collision import displacement_bounds

        self.scene = scene
        p = scene.params
        self.arm_need, self.self_need = rules.arm_needs(p.arm_clearance, p.self_clearance)
        # the tool body: the gun, or the point torch's solid (ArmScene.torch)
        self.with_gun = scene.gun >= 0 and (plan.gun is not None or scene.torch)
        self.tool_name = scene.bodies[scene.gun] if scene.gun >= 0 else "gun"
        r = plan.robot
        assert r is not None
        self.base = frame_matrix(r.base)
        self.tool = frame_matrix(r.tool)
        self.welds = np.array(
            [j.position for j in plan.joints if j.id in (leg.from_id, leg.to_id)], dtype=float
        ).reshape(-1, 3)
        g = plan.gun
        self.near = 0.0 if g is None else g.approach + g.exempt_radius
        self.exempt = 0.0 if g is None else g.exempt_radius
        self.gun_clearance = max(
            rules.gun_move_needs(p.gun_clearance, near_weld=False)[0], rules.TOUCH
        )
        if g is None and scene.torch:
            # the torch's zones: the leg's farthest stop (approach point or virtual joint)
            # from its weld plus the exempt ball (docs/robot-arm.md "Arm collisions")
            self.exempt = p.torch_exempt
            far = 0.0
            for j in plan.joints:
                if j.id in (leg.from_id, leg.to_id) and j.stop is not None:
                    far = max(far, float(np.linalg.norm(np.asarray(j.stop) - j.position)))
            self.near = far + p.torch_exempt
            self.gun_clearance = max(p.torch_clearance, rules.TOUCH)
        self.touch = rules.gun_move_needs(p.gun_clearance, near_weld=True)[0]
        links = [b for b in range(len(scene.bodies)) if b != scene.gun]
        # this check's bounds: each body's absolute displacement (no relative-joint masks)
        self.r_arm = scene.reach[links].max(axis=0)
        self.r_self = np.zeros(6)
        for u, v in scene.pairs:
            self.r_self = np.maximum(self.r_self, scene.reach[u] + scene.reach[v])
        self.r_gun = scene.reach[scene.gun] if scene.gun >= 0 else np.zeros(6)
        tcp = (np.asarray(scene.model.tip) @ self.tool)[:3, 3]
        self.r_tcp = displacement_bounds(scene.model, [5], [tcp[None]])[0]
        self.largest_need = max(self.arm_need, self.self_need, self.gun_clearance)
        self.gun_reach = scene.gun_reach(self.tool)
        self.count = 0

    def sample(
        self, q: np.ndarray, within: float | None = None, groups: np.ndarray | None = None
    ) -> np.ndarray:
        """(N, 8): arm, arm need, self, self need, gun, gun need, gun to the whole part,
        zone (weld index or -1); distances exact below ``within`` (mm), else that bound.
        ``groups``: (3,) bool, which of the arm links, the self pairs and the gun to measure
        (default all); the others are ``inf`` (proven already where a stretch is halved)."""
        g = np.ones(3, dtype=bool) if groups is None else np.asarray(groups, dtype=bool)
        self.count += len(q)
        d = self.scene.distances(
            q, within=within, links=bool(g[0]), pairs=bool(g[1]), gun=bool(g[2])
        )
        out = np.empty((len(q), 8))
        out[:, 0], out[:, 1] = d.arm, self.arm_need
        out[:, 2], out[:, 3] = d.self_distance, self.self_need
        out[:, 4], out[:, 5] = np.inf, 0.0
        out[:, 6], out[:, 7] = np.inf, -1
        if self.with_gun and g[2]:
            out[:, 4], out[:, 5], out[:, 6] = d.gun, self.gun_clearance, d.gun
            tcp = (self.base @ self.scene.model.fk(q) @ self.tool)[:, :3, 3]
            for i, t in enumerate(tcp):
                if not len(self.welds):
                    break
                dist = np.linalg.norm(self.welds - t, axis=1)
                w = int(np.argmin(dist))
                if dist[w] <= self.near:
                    # every triangle a gun point can come within `within` of, TCP this near
                    bound = within if within is not None else 1e4
                    radius = 100.0 * math.ceil((self.near + self.gun_reach + bound + 1.0) / 100)
                    local = self.scene.local_collider(self.welds[w], self.exempt, radius)
                    out[i, 4] = self.scene.gun_distances(q[i : i + 1], local, within)[0]
                    out[i, 5] = self.touch
                    out[i, 7] = w
        return out

    def failing(self, v: np.ndarray) -> str | None:
        for col, name in ((0, "arm links against the part"), (2, "arm links against each other")):
            if v[col] < v[col + 1]:
                return f"{name}: {v[col]:.3f} mm (needs {v[col + 1]:g})"
        if v[4] < v[5]:
            return f"{self.tool_name} against the part: {v[4]:.3f} mm (needs {v[5]:g})"
        return None

    def stretch_proven(
        self, qa: np.ndarray, qb: np.ndarray, va: np.ndarray, vb: np.ndarray
    ) -> bool:
        return bool(self.stretch_groups(qa, qb, va, vb).all())

    def stretch_groups(
        self, qa: np.ndarray, qb: np.ndarray, va: np.ndarray, vb: np.ndarray
    ) -> np.ndarray:
        """(3,) bool: the stretch ``qa -> qb`` proven for the arm links, the self pairs and
        the gun (each by the two-sided rule of :func:`~weldpath.environment.rules`)."""
        from weldpath.environment import rules

        dq = np.abs(qb - qa)
        out = np.ones(3, dtype=bool)
        out[0] = bool(rules.advancement_clear(va[0], vb[0], self.r_arm @ dq, self.arm_need))
        out[1] = bool(rules.advancement_clear(va[2], vb[2], self.r_self @ dq, self.self_need))
        if self.with_gun:
            disp = float(self.r_gun @ dq)
            # whole stretch to the whole part, or the gun rule's zones (environment.rules)
            gun = bool(rules.advancement_clear(va[6], vb[6], disp, self.gun_clearance))
            za, zb = int(va[7]), int(vb[7])
            if not gun and (za >= 0 or zb >= 0):
                ta = (self.base @ self.scene.model.fk(qa) @ self.tool)[:3, 3]
                tb = (self.base @ self.scene.model.fk(qb) @ self.tool)[:3, 3]
                gun = rules.zone_stretch_clear(
                    self.welds,
                    self.near,
                    (ta, tb),
                    float(self.r_tcp @ dq),
                    (za, zb),
                    (float(va[4]), float(vb[4])),
                    (float(va[6]), float(vb[6])),
                    disp,
                    self.touch,
                    self.gun_clearance,
                )
            out[2] = gun
        return out

    def largest_displacement(self, qa: np.ndarray, qb: np.ndarray) -> float:
        dq = np.abs(qb - qa)
        return float(max(self.r_arm @ dq, self.r_self @ dq, self.r_gun @ dq))


def _path_clear(
    plan: Plan, k: int, leg: Leg, q: np.ndarray, scene: Any, report: CheckReport
) -> bool:
    """Every segment of the leg's joint path (rad rows) proven clear; the first fault is
    reported."""
    probe = _PathProbe(plan, leg, scene)
    step = math.radians(scene.params.max_step_deg)
    where = f"leg {k} ({leg.from_id} -> {leg.to_id})"
    for seg in range(len(q) - 1):
        a, b = q[seg], q[seg + 1]
        n = max(1, math.ceil(float(np.abs(b - a).max()) / step))
        ts = np.linspace(0.0, 1.0, n + 1)
        qs = a + ts[:, None] * (b - a)
        # exact distances where a body is within its need + one step's displacement + 10 mm
        # (farther ones count as that far: a lower bound, all the proof needs)
        within = probe.largest_need + probe.largest_displacement(a, b) / n + LOOK
        vals = probe.sample(qs, within)
        for i in range(len(qs)):
            why = probe.failing(vals[i])
            if why is not None:
                report.fail(
                    "robot",
                    f"{where}: axes_path segment {seg} at {ts[i]:.3f} collides ({why})",
                    leg=k,
                    segment=seg,
                )
                return False
        for i in range(n):
            stack = [(qs[i], qs[i + 1], vals[i], vals[i + 1], ts[i], ts[i + 1])]
            while stack:
                qa, qb, va, vb, sa, sb = stack.pop()
                proven = probe.stretch_groups(qa, qb, va, vb)
                if proven.all():
                    continue
                if probe.largest_displacement(qa, qb) <= MIN_STRETCH:
                    report.fail(
                        "robot",
                        f"{where}: axes_path segment {seg} not proven clear near "
                        f"{(sa + sb) / 2:.4f}",
                        leg=k,
                        segment=seg,
                    )
                    return False
                qm, sm = (qa + qb) / 2, (sa + sb) / 2
                # only what is not proven over the stretch needs values inside it
                vm = probe.sample(qm[None], within, ~proven)[0]
                why = probe.failing(vm)
                if why is not None:
                    report.fail(
                        "robot",
                        f"{where}: axes_path segment {seg} at {sm:.3f} collides ({why})",
                        leg=k,
                        segment=seg,
                    )
                    return False
                stack += [(qm, qb, vm, vb, sm, sb), (qa, qm, va, vm, sa, sm)]
    return True
