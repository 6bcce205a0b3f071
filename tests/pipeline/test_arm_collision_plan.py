"""Arm collisions in a plan (issue 16): a post blocks the arm, not the torch, on the way to one
weld; that weld is ``arm collides``, the others are served with clear links; the check
re-derives the reason and catches axes moved into the part and axes paths through it.

The scene: a strip 60 mm wide and 2 m long (y) with three welds on top at y = -900, 0, 900;
the KUKA KR 210 stands 1,800 mm away along -x, 600 mm below, facing it. A post (200 x 200 mm,
1.7 m tall) stands half-way between the robot and the first weld: the arm's links pass through
it to reach that weld at every turn of the torch, while the torch (a point) and the weld are
far from it. The grid is cropped round the strip (the legs of the TCP stay there).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
from tests.pipeline.scenes import quick_legs

import weldpath
from weldpath.check import CheckReport, check_plan
from weldpath.check.arm import arm_scene, check_axes_path
from weldpath.environment import EnvironmentParams, GridParams
from weldpath.inputs import load_workpiece
from weldpath.model.plan import REASON_ARM_COLLIDES, Plan
from weldpath.pipeline import plan as plan_job
from weldpath.pipeline.arm import ArmParams
from weldpath.pipeline.config import PlanParams

BASE = (-1800.0, 0.0, -600.0, 0.0)
WELDS = {"near_post": -900.0, "middle": 0.0, "far": 900.0}

pytest.importorskip("coal")


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("postscene")
    strip = trimesh.creation.box(extents=(60.0, 2000.0, 4.0))
    strip.apply_translation((0.0, 0.0, -2.0))
    strip.export(folder / "strip.stl")
    post = trimesh.creation.box(extents=(200.0, 200.0, 1700.0))
    post.apply_translation((-900.0, -450.0, 750.0))
    post.export(folder / "post.stl")
    rows = [f"{jid},0,{y},0,0,0,1" for jid, y in WELDS.items()]
    (folder / "joints.csv").write_text("id,x,y,z,nx,ny,nz\n" + "\n".join(rows) + "\n")
    return folder


def _params(**arm: object) -> PlanParams:
    grid = GridParams(cell=10.0, bounds=(-60.0, -1000.0, -30.0, 60.0, 1000.0, 60.0))
    return PlanParams(
        environment=EnvironmentParams(grid=grid),
        legs=quick_legs(),
        arm=ArmParams("kr210", base=BASE, **arm),  # type: ignore[arg-type]
        skip_unreachable=True,
    )


@pytest.fixture(scope="module")
def planned(scene: Path, tmp_path_factory: pytest.TempPathFactory) -> Plan:
    work = load_workpiece([scene / "strip.stl", scene / "post.stl"])
    p = plan_job(work, weldpath.read_joints(scene / "joints.csv"), _params())
    out = tmp_path_factory.mktemp("postplan")
    return weldpath.load_plan(weldpath.write_plan(p, out / "plan.json"))


def test_the_post_blocks_the_arm_at_one_weld(planned: Plan) -> None:
    p = planned
    assert [(u.id, u.reason) for u in p.unreachable] == [("near_post", REASON_ARM_COLLIDES)]
    assert sorted(p.sequence) == ["far", "middle"]
    report = check_plan(p)
    assert report.ok, report.failures
    assert report.checked["robot_arm_clear"] == 2
    assert report.checked["robot_arm_collides_rederived"] == 1


def test_without_the_collision_check_the_arm_goes_through_the_post(scene: Path) -> None:
    work = load_workpiece([scene / "strip.stl", scene / "post.stl"])
    p = plan_job(work, weldpath.read_joints(scene / "joints.csv"), _params(check_collisions=False))
    assert p.unreachable == ()
    assert sorted(p.sequence) == sorted(WELDS)
    # the check (its rule from the plan: collisions off) warns and does not fail the axes
    report = check_plan(p)
    assert any("check_collisions off" in w for w in report.warnings)


def _scene_of(plan: Plan) -> object:
    from weldpath.check.arm import load_plan_robot
    from weldpath.check.provenance import load_meshes

    report = CheckReport()
    model = load_plan_robot(plan, report)
    tris = load_meshes(plan, report)
    assert model is not None and tris is not None
    return arm_scene(plan, model, tris, report)


def _aimed_at_post(p: Plan, axes: np.ndarray) -> np.ndarray:
    """``axes`` (degrees) with axis 1 turned so the arm points at the post (the direction of
    the near weld, 26.6 degrees off the robot's x axis; the sign from the URDF's FK)."""
    from weldpath.check.arm import frame_matrix
    from weldpath.inputs.robot import load_robot

    assert p.robot is not None
    model = load_robot(p.robot.urdf.path)
    base = frame_matrix(p.robot.base)
    for angle in (26.6, -26.6):
        q = np.array(axes, dtype=np.float64)
        q[0] = angle
        elbow = (base @ model.joint_frames(np.radians(q))[2])[:3, 3]
        if elbow[1] < -200.0:
            return q
    raise AssertionError("no turn of axis 1 aims the arm at the post")


def _with_axes(p: Plan, jid: str, axes: np.ndarray) -> Plan:
    poses = [dataclasses.replace(q, axes=axes) if q.id == jid else q for q in p.poses]
    return dataclasses.replace(p, poses=tuple(poses))


def test_axes_moved_into_the_post_fail(planned: Plan) -> None:
    p = planned
    pose = next(q for q in p.poses if q.id == "middle")
    assert pose.axes is not None
    axes = _aimed_at_post(p, pose.axes)
    scene = _scene_of(p)
    assert not scene.clear(np.radians(axes)[None], gun_exempt=True)[0]  # type: ignore[attr-defined]
    messages = [f.message for f in check_plan(_with_axes(p, "middle", axes)).failures]
    assert any("middle" in m and "from the part" in m for m in messages), messages


def _with_path(p: Plan, k: int, rows: np.ndarray | None, **robot: object) -> Plan:
    legs = list(p.legs)
    legs[k] = dataclasses.replace(legs[k], axes_path=rows)
    assert p.robot is not None
    return dataclasses.replace(
        p,
        legs=tuple(legs),
        robot=dataclasses.replace(p.robot, **robot),  # type: ignore[arg-type]
    )


def _leg_between_welds(p: Plan) -> tuple[int, np.ndarray, np.ndarray]:
    axes = {q.id: q.axes for q in p.poses if q.axes is not None}
    k = next(i for i, leg in enumerate(p.legs) if leg.from_id in axes and leg.to_id in axes)
    leg = p.legs[k]
    return k, np.asarray(axes[leg.from_id]), np.asarray(axes[leg.to_id])


def _lifted(p: Plan, axes: np.ndarray, height: float) -> np.ndarray:
    """The joint vector (degrees) nearest ``axes`` whose TCP is ``height`` mm straight above
    the TCP at ``axes``, same orientation (negative: below)."""
    from weldpath.check.arm import frame_matrix
    from weldpath.inputs.robot import load_robot
    from weldpath.robot.kinematics import ArmKinematics

    assert p.robot is not None
    model = load_robot(p.robot.urdf.path)
    base, tool = frame_matrix(p.robot.base), frame_matrix(p.robot.tool)
    q0 = np.radians(axes)
    tcp = base @ model.fk(q0) @ tool
    tcp[2, 3] += height
    found = ArmKinematics(model).ik((np.linalg.inv(base) @ tcp @ np.linalg.inv(tool))[None])
    q = found.q[0][found.valid[0]]
    q = q[model.within_limits(q, 0.0)]
    assert len(q), "no arm pose reaches the moved TCP"
    return np.degrees(q[np.argmin(np.abs(q - q0).max(axis=1))])


def test_an_axes_path_through_the_post_fails_and_a_clear_one_passes(planned: Plan) -> None:
    p = planned
    k, a, b = _leg_between_welds(p)
    report = CheckReport()
    check_axes_path(_with_path(p, k, np.array([a, b])), None, report)  # no meshes: shape only
    assert report.ok, report.failures
    # clear: up off the strip, across 100 mm above it, down (the torch's body clears it)
    up_a, up_b = _lifted(p, a, 100.0), _lifted(p, b, 100.0)
    clear = _with_path(p, k, np.array([a, up_a, up_b, b]))
    report = check_plan(clear)
    assert report.ok, report.failures
    assert report.checked["robot_axes_paths_proven"] == 1
    via = _aimed_at_post(p, (a + b) / 2)  # swings the arm through the post and back
    messages = [f.message for f in check_plan(_with_path(p, k, np.array([a, via, b]))).failures]
    assert any(f"leg {k}" in m and "collides" in m for m in messages), messages


def test_axes_path_ends_limits_and_unproven_legs(planned: Plan) -> None:
    p = planned
    k, a, b = _leg_between_welds(p)
    off = a.copy()
    off[2] += 0.5
    msgs = [f.message for f in check_plan(_with_path(p, k, np.array([off, b]))).failures]
    assert any("first row" in m for m in msgs), msgs
    beyond = a.copy()
    beyond[0] = 200.0
    msgs = [f.message for f in check_plan(_with_path(p, k, np.array([a, beyond, b]))).failures]
    assert any("beyond its limits" in m for m in msgs), msgs
    # with a home (plans with joint-space legs) a leg without a path must be listed unproven
    home = np.array([0.0, -90.0, 90.0, 0.0, 45.0, 0.0])
    msgs = [f.message for f in check_plan(_with_path(p, k, None, home=home)).failures]
    assert any("unproven_legs" in m for m in msgs), msgs
    listed = _with_path(p, k, None, home=home, unproven_legs=tuple(range(len(p.legs))))
    assert not [f for f in check_plan(listed).failures if "unproven" in f.message]


def test_segment_clear_agrees_with_the_check(planned: Plan) -> None:
    """The planner's segment test (robot/collision.py) and the check's own loop agree on the
    leg through the post and on the direct one."""
    p = planned
    _, a, b = _leg_between_welds(p)
    scene = _scene_of(p)
    qa, qb = np.radians(a), np.radians(b)
    via = np.radians(_aimed_at_post(p, (a + b) / 2))
    assert scene.segment_clear(qa, qb, gun_exempt=True).clear  # type: ignore[attr-defined]
    v = scene.segment_clear(qa, via, gun_exempt=True)  # type: ignore[attr-defined]
    assert not v.clear and "against the part" in v.what
    assert math.isfinite(v.fraction)


def test_a_gun_legs_axes_path_with_the_gun_rules_zones(tmp_path: Path) -> None:
    """The C-gun on the KR 210 at the flange welds of the gun-on-arm test: the axes path
    from the IK of a gun leg's TCP poses (retract, move, approach) is proven, the gun
    touching the sheet only inside the weld zones; a path whose electrode pierces the sheet
    halfway between the welds is not. The planner's segment test agrees."""
    from tests.environment.test_gun_access import flange_scene, triangles

    from weldpath.check.arm import frame_matrix, load_plan_robot
    from weldpath.environment.gun_moves import pose_matrix
    from weldpath.pipeline.gun import GunParams
    from weldpath.robot.collision import GunZones
    from weldpath.robot.kinematics import ArmKinematics
    from weldpath.robot.reach import Placement

    tri = triangles(flange_scene(width=25.0, wall=50.0, length=150.0, depth=100.0))
    mesh = trimesh.Trimesh(**trimesh.triangles.to_kwargs(tri), process=False)
    mesh.export(tmp_path / "flange.stl")
    rows = [f"w{i},0,{y},0,0,0,1" for i, y in enumerate((-90.0, -45.0, 0.0, 45.0, 90.0))]
    (tmp_path / "joints.csv").write_text("id,x,y,z,nx,ny,nz\n" + "\n".join(rows) + "\n")
    params = PlanParams(
        legs=quick_legs(),
        gun=GunParams("c-gun"),
        arm=ArmParams("kr210", base=(-1400.0, 0.0, -600.0, 0.0)),
        skip_unreachable=True,
    )
    work = load_workpiece([tmp_path / "flange.stl"])
    made = plan_job(work, weldpath.read_joints(tmp_path / "joints.csv"), params)
    p = weldpath.load_plan(weldpath.write_plan(made, tmp_path / "out" / "plan.json"))
    assert p.robot is not None and p.gun is not None
    model = load_plan_robot(p, CheckReport())
    kin = ArmKinematics(model)
    placement = Placement(frame_matrix(p.robot.base), frame_matrix(p.robot.tool))
    axes = {q.id: q.axes for q in p.poses if q.axes is not None}
    k = next(
        i
        for i, leg in enumerate(p.legs)
        if leg.from_id in axes and leg.to_id in axes and leg.tcp_poses is not None
    )
    leg = p.legs[k]
    assert leg.tcp_poses is not None
    tcp = np.array([pose_matrix(r) for r in leg.tcp_poses])
    ik = kin.ik(placement.flange_poses(tcp), turns=True)
    prev = np.radians(axes[leg.from_id])
    path = [prev]
    for i in range(1, len(tcp)):  # the IK solution nearest the previous row
        cand = ik.q[i][ik.valid[i]]
        prev = cand[int(np.argmin(np.abs(cand - prev).max(axis=1)))]
        path.append(prev)
    rows_deg = np.degrees(np.array(path))
    np.testing.assert_allclose(rows_deg[-1], axes[leg.to_id], atol=1e-6)
    rows_deg[-1] = axes[leg.to_id]
    # a tampered path: through the from-weld's pose moved to halfway between the two welds
    # (outside both exempt balls) and 25 mm into the sheet, where the electrode pierces it
    pierce = tcp[0].copy()
    mid = np.mean([j.position for j in p.joints if j.id in (leg.from_id, leg.to_id)], axis=0)
    pierce[:3, 3] = mid + 25.0 * pierce[:3, 2]
    sol = kin.ik(placement.flange_poses(pierce[None]), turns=True)
    cand = sol.q[0][sol.valid[0]]
    assert len(cand)
    q_in = cand[int(np.argmin(np.abs(cand - np.radians(axes[leg.from_id])).max(axis=1)))]
    direct = np.array([axes[leg.from_id], np.degrees(q_in), axes[leg.to_id]])
    # only leg k has a path (whatever the planner gave the others), the others listed unproven
    others = tuple(i for i in range(len(p.legs)) if i != k)
    bare = dataclasses.replace(
        p, legs=tuple(dataclasses.replace(leg, axes_path=None) for leg in p.legs)
    )
    good = check_plan(_with_path(bare, k, rows_deg, unproven_legs=others))
    assert good.ok, good.failures
    assert good.checked["robot_axes_paths_proven"] == 1
    missing = check_plan(_with_path(bare, k, rows_deg, unproven_legs=()))
    assert any("unproven_legs" in f.message for f in missing.failures), missing.failures
    bad = check_plan(_with_path(bare, k, direct, unproven_legs=others))
    assert any(f"leg {k}" in f.message for f in bad.failures), bad.failures
    # the planner's segment test, with the gun's zones at the two welds
    scene = _scene_of(p)
    welds = np.array([j.position for j in p.joints if j.id in (leg.from_id, leg.to_id)])
    zones = GunZones(
        frame_matrix(p.robot.tool), welds, p.gun.approach + p.gun.exempt_radius, p.gun.exempt_radius
    )
    q = np.radians(rows_deg)
    assert all(
        scene.segment_clear(q[i], q[i + 1], zones=zones).clear  # type: ignore[attr-defined]
        for i in range(len(q) - 1)
    )
    qd = np.radians(direct)
    assert not scene.segment_clear(qd[0], qd[1], zones=zones).clear  # type: ignore[attr-defined]


def test_the_checks_path_loop_never_misses_a_dense_collision(planned: Plan) -> None:
    """The leg's proven joint path bent part of the way towards the post, 0 to 100 %: where
    the check proves a bent path, every dense sample (0.05 degrees apart) is clear; the
    unbent path is proven and the fully bent one is not, so both sides are tested."""
    from weldpath.check.arm import load_plan_robot

    p = planned
    k, _, _ = _leg_between_welds(p)
    path = p.legs[k].axes_path
    assert path is not None and len(path) >= 3
    path = np.asarray(path, dtype=np.float64)
    scene = _scene_of(p)
    model = load_plan_robot(p, CheckReport())
    post = _aimed_at_post(p, path[len(path) // 2])
    proven = []
    for share in np.linspace(0.0, 1.0, 6):
        rows = path.copy()
        rows[1:-1, 0] += share * (post[0] - rows[1:-1, 0])  # axis 1 towards the post
        report = CheckReport()
        check_axes_path(_with_path(p, k, rows), None, report, model=model, scene=scene)
        proven.append(report.ok)
        if not report.ok:
            continue  # (the property: proven => every dense sample clear)
        steps = [
            max(1, math.ceil(float(np.abs(rows[i + 1] - rows[i]).max()) / 0.05))
            for i in range(len(rows) - 1)
        ]
        dense = np.concatenate(
            [
                np.radians(rows[i] + np.linspace(0, 1, n + 1)[:, None] * (rows[i + 1] - rows[i]))
                for i, n in enumerate(steps)
            ]
        )
        assert scene.clear(dense, gun_exempt=True).all()  # type: ignore[attr-defined]
    assert proven[0] and not proven[-1], proven
