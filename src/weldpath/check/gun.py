"""``weldpath check`` for plans made with a gun (``gun`` in the plan file, docs/gun.md).

* ``gun`` files: ``gun.stl`` and ``gun.toml`` beside the plan with the recorded sha256, and the
  recorded TCP and opening are the file's;
* every weld pose: the whole gun (open and closed), placed at the pose, keeps the gun rule
  part by part with exact distances (:func:`weldpath.environment.gun_access.verify_weld_pose`),
  so does every jaw position of the closing stroke between them
  (:func:`weldpath.environment.gun_moves.check_closing`), and its electrode axis is within
  ``tilt_max`` of ``-normal``;
* every leg's ``tcp_poses``: they start and end at the weld poses, pass the recorded
  pre-positions and follow the leg's waypoints, and the open gun is proven clear along them
  (samples 2 mm and 1 degree apart, conservative advancement between them,
  :func:`weldpath.environment.gun_moves.check_tcp_path`); a leg without them must be listed in
  ``gun.unproven_legs`` (a warning: it is not proven, and ``weldpath export`` refuses it);
* every joint listed as ``gun collides at every orientation`` is searched again over the
  recorded orientations: a clear one is a failure, so a plan cannot skip welds that way.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import Any

import numpy as np

from weldpath.check.report import CheckReport
from weldpath.errors import WeldpathError
from weldpath.model.plan import REASON_APPROACH, REASON_GUN, GunRecord, Plan

#: mm: TCP poses must join the weld poses, pre-positions and waypoints to this
POS_TOL = 1e-6


def _matrix(row: np.ndarray) -> np.ndarray:
    from weldpath.inputs.gun.model import matrix_of_quaternion

    t = np.eye(4)
    q = np.asarray(row[3:7], dtype=np.float64)
    t[:3, :3] = matrix_of_quaternion(q / np.linalg.norm(q))
    t[:3, 3] = row[:3]
    return t


def access_params(g: GunRecord) -> Any:
    """The search and rule parameters the plan's gun was planned with."""
    from weldpath.environment.gun_access import GunAccessParams

    return GunAccessParams(
        rotations=g.rotations,
        tilt_max=g.tilt_max,
        tilt_rings=g.tilt_rings,
        tilt_directions=g.tilt_directions,
        gun_clearance=g.clearance,
        exempt_radius=g.exempt_radius,
        approach=g.approach,
        flip=g.flip,
    )


def load_plan_gun(plan: Plan, report: CheckReport) -> Any:
    """The plan's gun, loaded from its files after their sha256 (``None`` with a failure)."""
    g = plan.gun
    assert g is not None
    if g.gun is not None:
        return g.gun
    for ref, what in ((g.mesh, "mesh"), (g.toml, "toml")):
        p = Path(ref.path)
        if not p.is_file():
            report.fail("gun", f"gun {what} {ref.path} not found: the gun cannot be checked")
            return None
        digest = hashlib.sha256(p.read_bytes()).hexdigest()
        if digest != ref.sha256:
            report.fail(
                "gun",
                f"gun {what} {p.name} has sha256 {digest[:12]}..., the plan was made with "
                f"{ref.sha256[:12]}...: another gun",
            )
            return None
    from weldpath.inputs.gun import load_gun

    try:
        gun = load_gun(g.toml.path)
    except WeldpathError as exc:
        report.fail("gun", f"cannot load the gun: {exc}")
        return None
    tcp = np.concatenate([gun.tcp_position, gun.tcp_quaternion])
    if float(np.abs(tcp - g.tcp).max()) > 1e-6 or abs(gun.opening - g.opening) > 1e-6:
        report.fail("gun", "the recorded TCP or opening is not the gun file's")
        return None
    return gun


def plan_gun_scene(plan: Plan, triangles: np.ndarray, report: CheckReport) -> Any:
    """(gun, scene, search parameters) of the plan's gun against ``triangles``: the gun
    loaded by :func:`load_plan_gun`, its BVH scene built once (``None`` with a failure)."""
    assert plan.gun is not None
    gun = load_plan_gun(plan, report)
    if gun is None:
        return None
    from weldpath.environment.gun_access import prepare_gun_scene

    scene = prepare_gun_scene(gun, triangles, None, ["workpiece"])
    return gun, scene, access_params(plan.gun)


def check_gun(plan: Plan, triangles: np.ndarray, report: CheckReport) -> None:
    """Every check of the module docstring (nothing for a plan without a gun)."""
    if plan.gun is None:
        return
    found = plan_gun_scene(plan, triangles, report)
    if found is None:
        return
    gun, scene, params = found
    _weld_poses(plan, gun, scene, params, report)
    _legs(plan, scene, params, report)
    _unreachable(plan, scene, params, report, triangles)


def _weld_poses(plan: Plan, gun: Any, scene: Any, params: Any, report: CheckReport) -> None:
    from weldpath.environment.gun_access import verify_weld_pose
    from weldpath.environment.gun_moves import check_closing

    poses = {p.id: p for p in plan.poses}
    welds = {w.id for w in plan.gun.welds} if plan.gun is not None else set()
    flipped = {w.id for w in plan.gun.welds if w.flipped} if plan.gun is not None else set()
    if flipped and not params.flip:
        report.fail(
            "gun",
            f"{len(flipped)} weld(s) have the electrode axis round +normal (flipped: "
            f"{sorted(flipped)[:10]}), but the plan's gun was searched without flip",
        )
    checked = 0
    for jid in plan.sequence:
        pose = poses.get(jid)
        if pose is None:
            continue  # (the poses check names it)
        if jid not in welds:
            report.fail("gun", f"joint {jid}: welded, but the plan's gun has no entry for it")
        t = _matrix(np.concatenate([pose.position, pose.quaternion]))
        z, n = t[:3, 2], np.asarray(pose.normal, dtype=np.float64)
        sign = -1.0 if jid in flipped else 1.0
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(-z @ n) * sign))))
        if tilt > params.tilt_max + 1e-6:
            report.fail(
                "gun",
                f"joint {jid}: the electrode axis is {tilt:.3f} deg from "
                f"{'+' if sign < 0 else '-'}normal, more than tilt_max {params.tilt_max:g}",
                joint=jid,
            )
        verdict = verify_weld_pose(scene, gun, t, np.asarray(pose.position), params)
        closing = check_closing(scene, gun, t, np.asarray(pose.position), params)
        checked += 1
        if verdict.clear and not closing.ok:
            f = closing.faults[0]
            report.fail(
                "gun",
                f"joint {jid}: closing the gun, its {f.part} comes {f.distance:.3f} mm from "
                f"the workpiece at {100 * f.s:.0f} % of the stroke",
                joint=jid,
                part=f.part,
            )
        if not verdict.clear:
            report.fail(
                "gun",
                f"joint {jid}: the gun's {verdict.part} comes {verdict.distances[verdict.part]:.3f}"
                f" mm from the workpiece at the weld pose (margin {verdict.margin:.3f} mm)",
                joint=jid,
                part=verdict.part,
            )
    report.checked["gun_welds"] = checked


def _legs(plan: Plan, scene: Any, params: Any, report: CheckReport) -> None:
    from weldpath.environment.gun_moves import check_tcp_path

    g = plan.gun
    assert g is not None
    pre = {w.id: w.pre_pose for w in g.welds}
    poses = {p.id: np.concatenate([p.position, p.quaternion]) for p in plan.poses}
    welds = np.array([poses[j][:3] for j in plan.sequence if j in poses]).reshape(-1, 3)
    proven = 0
    listed = set(g.unproven_legs)
    for k, leg in enumerate(plan.legs):
        rows = leg.tcp_poses
        if rows is None:
            if k not in listed:
                report.fail("gun", "no tcp_poses and not listed as unproven", leg=k)
            continue
        rows = np.asarray(rows, dtype=np.float64)
        fault = _leg_shape(rows, leg, poses, pre)
        if fault is not None:
            report.fail("gun", fault, leg=k)
            continue
        res = check_tcp_path(scene, rows, welds, params, first_fault=True)
        if not res.ok:
            f = res.faults[0]
            report.fail(
                "gun",
                f"the open gun's {f.part} comes {f.distance:.3f} mm from the workpiece between "
                f"tcp_poses {f.segment} and {f.segment + 1} (needs {f.need:.3f} mm)",
                leg=k,
            )
            continue
        proven += 1
    if listed:
        report.warnings.append(
            f"{len(listed)} leg(s) are not proven clear for the gun (gun.unproven_legs): "
            "weldpath export refuses the plan"
        )
    report.checked["gun_legs"] = proven


def _leg_shape(
    rows: np.ndarray, leg: Any, poses: dict[str, np.ndarray], pre: dict[str, np.ndarray]
) -> str | None:
    """Why the TCP poses of ``leg`` do not run weld pose -> pre-position -> waypoints ->
    pre-position -> weld pose, or ``None``."""
    if rows.ndim != 2 or rows.shape[1] != 7 or not np.isfinite(rows).all():
        return "tcp_poses are not finite rows of 7 numbers"
    norms = np.linalg.norm(rows[:, 3:], axis=1)
    if np.abs(norms - 1.0).max() > 1e-6:
        return "tcp_poses hold a quaternion that is not a unit quaternion"
    body = rows
    for end, jid in ((0, leg.from_id), (-1, leg.to_id)):
        if jid in poses:
            row = rows[end]
            if float(np.linalg.norm(row[:3] - poses[jid][:3])) > POS_TOL or (
                abs(abs(float(row[3:] @ poses[jid][3:])) - 1.0) > 1e-9
            ):
                return (
                    f"tcp_poses do not {'start' if end == 0 else 'end'} at joint {jid}'s weld pose"
                )
    if leg.from_id in poses:
        body = body[1:]
    if leg.to_id in poses:
        body = body[:-1]
    wp = np.asarray(leg.waypoints, dtype=np.float64)
    if len(body) != len(wp) or float(np.abs(body[:, :3] - wp).max(initial=0.0)) > POS_TOL:
        return "tcp_poses do not follow the leg's waypoints"
    for end, jid in ((0, leg.from_id), (-1, leg.to_id)):
        if jid in pre:
            r, want = body[end], pre[jid]
            if float(np.linalg.norm(r[:3] - want[:3])) > POS_TOL or (
                abs(abs(float(r[3:] @ want[3:])) - 1.0) > 1e-9
            ):
                return f"tcp_poses do not pass joint {jid}'s pre-position"
    return None


def _sides(joint: Any, triangles: np.ndarray) -> list[np.ndarray]:
    """The normals the planner may have searched a joint with: its own, or for a joint
    without one both sides of the nearest mesh face (the planner took the side of a virtual
    joint the plan does not keep for skipped joints)."""
    if joint.normal is not None:
        n = np.asarray(joint.normal, dtype=np.float64)
        return [n / np.linalg.norm(n)]
    from weldpath.robot.poses import nearest_normals

    p = np.asarray(joint.position, dtype=np.float64)
    found = nearest_normals(triangles, p[None], p[None] + np.array([[0.0, 0.0, 1.0]]))[0]
    if found is None:
        found = nearest_normals(triangles, p[None], p[None] + np.array([[1.0, 0.0, 0.0]]))[0]
    n = found if found is not None else np.array([0.0, 0.0, 1.0])
    return [n, -n]


def _unreachable(
    plan: Plan, scene: Any, params: Any, report: CheckReport, triangles: np.ndarray
) -> None:
    """Gun-unreachable joints searched again (a clear orientation on every side the planner
    may have used is a failure); approach-unreachable ones too (a warning)."""
    from weldpath.environment.gun_access import choose_pose, search_weld
    from weldpath.environment.gun_moves import approach_move

    joints = {j.id: j for j in plan.joints}
    done = 0
    for u in plan.unreachable:
        if u.reason not in (REASON_GUN, REASON_APPROACH):
            continue
        j = joints.get(u.id)
        if j is None:
            continue
        searches = [
            search_weld(scene, np.asarray(j.position, dtype=np.float64), n, params)
            for n in _sides(j, triangles)[: 1 if params.flip else 2]  # (flip: both sides)
        ]
        done += 1
        choices = [choose_pose(s, None, params) for s in searches]
        w, choice = searches[0], choices[0]
        if any(c is None for c in choices):
            choice = None
        if u.reason == REASON_GUN and choice is not None:
            report.fail(
                "unreachable",
                f"joint {u.id} is listed as {REASON_GUN!r}, but {int(w.clear.sum())} of "
                f"{len(w.clear)} orientations are clear",
                joint=u.id,
            )
        elif u.reason == REASON_APPROACH and choice is not None:
            move = approach_move(scene, w.poses()[choice], params)
            if move.direction is not None:
                report.warnings.append(
                    f"joint {u.id}: listed as {REASON_APPROACH!r}; the gun's approach is "
                    "clear at its best orientation (its pre-position may lie outside the "
                    "cells the legs can reach, or the robot arm may not follow it: not "
                    "re-derived)"
                )
    report.checked["gun_unreachable_rederived"] = done
