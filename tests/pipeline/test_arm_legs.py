"""The arm's joint-space legs on the flange scene of tests/pipeline/test_arm_plan.py.

Every leg gets an ``axes_path`` that starts and ends on the welds' chosen axes, whose forward
kinematics follows the TCP guide (the torch's weld -> waypoints -> weld path), and a motion
time from the axis limits. A joint-space obstacle across the middle of a leg's guide makes
the leg need RRT-Connect; a goal in another configuration makes it replan between retract
and approach.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tests.pipeline.test_arm_plan import BASE, planned, scene  # noqa: F401 (fixtures)

from weldpath.model.plan import Plan
from weldpath.pipeline.arm import ArmParams, make_arm
from weldpath.pipeline.arm_legs import leg_rng, torch_rows
from weldpath.pipeline.config import PlanParams
from weldpath.robot.motion.legs import (
    AT_WELD,
    BLOCKED,
    MISMATCH,
    LimitsOnly,
    plan_joint_leg,
    resample,
)
from weldpath.robot.motion.params import ArmLegParams
from weldpath.robot.motion.timing import motion_time


@pytest.fixture(scope="module")
def arm() -> object:
    return make_arm(ArmParams("kr210", base=BASE), None)


def _poses(p: Plan) -> dict[str, object]:
    return {q.id: q for q in p.poses if q.axes is not None}


def _dense(path: np.ndarray, step: float = math.radians(0.25)) -> np.ndarray:
    out = [path[:1]]
    for a, b in itertools.pairwise(path):
        n = max(1, math.ceil(float(np.abs(b - a).max()) / step))
        out.append(a + np.linspace(0, 1, n + 1)[1:, None] * (b - a))
    return np.concatenate(out)


def _distance_to_polyline(x: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(N,) distance of points (N, 3) to a polyline (M, 3)."""
    a, b = poly[:-1], poly[1:]
    d = b - a
    L = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
    t = np.clip(np.einsum("nij,ij->ni", x[:, None, :] - a[None], d) / L, 0.0, 1.0)
    closest = a[None] + t[..., None] * d[None]
    return np.asarray(np.linalg.norm(x[:, None, :] - closest, axis=-1).min(axis=1))


def test_every_leg_has_an_axes_path_from_weld_axes_to_weld_axes(
    planned: tuple[Plan, Path],  # noqa: F811
) -> None:
    p, _ = planned
    poses = _poses(p)
    assert p.robot is not None and p.robot.unproven_legs == ()
    assert len(p.legs) == 3
    assert p.statistics.arm is not None
    stats = p.statistics.arm.legs
    assert stats is not None
    assert stats.unproven == 0 and stats.guided + stats.rrt == len(p.legs)
    from weldpath.inputs.robot import load_robot

    model = load_robot("kr210")
    for leg in p.legs:
        assert leg.axes_path is not None and leg.axes_path.shape[1] == 6
        np.testing.assert_array_equal(leg.axes_path[0], poses[leg.from_id].axes)  # type: ignore[attr-defined]
        np.testing.assert_array_equal(leg.axes_path[-1], poses[leg.to_id].axes)  # type: ignore[attr-defined]
        q = np.radians(leg.axes_path)
        assert model.within_limits(q).all()
        t = motion_time(q, model.velocity, model.acceleration).total
        assert leg.motion_s is not None and leg.motion_s == pytest.approx(t) and t > 0
    assert stats.motion_s == pytest.approx(sum(leg.motion_s or 0 for leg in p.legs))


def test_the_axes_paths_follow_the_tcp_guide(
    planned: tuple[Plan, Path],  # noqa: F811
    arm: object,
) -> None:
    """FK of the joint path, sampled densely, stays within the merge tolerance (plus the
    straight-joint-move error over one guide step) of the TCP guide; the rows lie on it."""
    p, _ = planned
    poses = _poses(p)
    for leg in p.legs:
        assert leg.axes_path is not None
        rows = torch_rows(leg, poses[leg.from_id], poses[leg.to_id])  # type: ignore[arg-type]
        tcp = arm.placement.tcp_poses(arm.kin.fk(np.radians(leg.axes_path)))  # type: ignore[attr-defined]
        assert _distance_to_polyline(tcp[:, :3, 3], rows[:, :3]).max() < 1e-6
        dense = arm.placement.tcp_poses(arm.kin.fk(_dense(np.radians(leg.axes_path))))  # type: ignore[attr-defined]
        assert _distance_to_polyline(dense[:, :3, 3], rows[:, :3]).max() < 1.5
        # fewer rows than guide samples: collinear stretches were merged
        tcp_s, _ = resample(rows, 20.0, 5.0)
        assert len(leg.axes_path) <= len(tcp_s)


class JointBox:
    """A toy ArmValidity: a box in joint space (axes 1-3) around ``centre`` is blocked."""

    def __init__(self, centre: np.ndarray, half: float) -> None:
        self.centre, self.half = centre, half

    def clear(self, q: np.ndarray, gun_exempt: bool = False) -> np.ndarray:
        q = np.atleast_2d(q)
        return np.asarray(np.abs(q[:, :3] - self.centre[:3]).max(axis=1) >= self.half)

    def segment_clear(self, q0: np.ndarray, q1: np.ndarray, gun_exempt: bool = False) -> Any:
        from weldpath.robot.motion.legs import Verdict

        n = max(2, math.ceil(float(np.abs(q1 - q0).max()) / 1e-3) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        return Verdict(bool(self.clear(q0 + t * (q1 - q0)).all()))


def _leg_inputs(p: Plan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    poses = _poses(p)
    leg = p.legs[0]
    rows = torch_rows(leg, poses[leg.from_id], poses[leg.to_id])  # type: ignore[arg-type]
    qa = np.radians(poses[leg.from_id].axes)  # type: ignore[attr-defined]
    qb = np.radians(poses[leg.to_id].axes)  # type: ignore[attr-defined]
    return rows, qa, qb


def _detour(rows: np.ndarray) -> np.ndarray:
    """A long guide between the leg's two weld poses: retract 300 mm up, 400 mm out to the
    side and back, down again (the orientations of the two ends)."""
    up, side = np.array([0.0, 0.0, 300.0]), np.array([400.0, 0.0, 0.0])
    top0, top1 = rows[0, :3] + up, rows[-1, :3] + up
    out = 0.5 * (top0 + top1) + side
    return np.array([rows[0], [*top0, *rows[0, 3:]], [*out, *rows[0, 3:]],
                     [*top1, *rows[-1, 3:]], rows[-1]])  # fmt: skip


def test_an_obstacle_across_the_guide_needs_rrt(
    planned: tuple[Plan, Path],  # noqa: F811
    arm: object,
) -> None:
    p, _ = planned
    rows, qa, qb = _leg_inputs(p)
    # a long leg: retract 300 mm up, 400 mm out to the side and back, down again; the
    # obstacle sits in joint space where the guide is out at the side
    rows = _detour(rows)
    out = rows[2, :3]  # the side point
    k, pl = arm.kin, arm.placement  # type: ignore[attr-defined]
    params = ArmLegParams(step_mm=10.0)
    free = plan_joint_leg(k, pl, rows, (True, True), qa, qb, LimitsOnly(k.model.lower,
                          k.model.upper), np.random.default_rng(0), params)  # fmt: skip
    assert free.guided and free.path is not None
    dense = _dense(free.path)
    tcp = pl.tcp_poses(k.fk(dense))[:, :3, 3]
    mid = dense[int(np.argmin(np.linalg.norm(tcp - out, axis=1)))]
    wall = JointBox(mid, math.radians(2.0))
    assert not all(wall.segment_clear(a, b).clear for a, b in itertools.pairwise(free.path))
    res = plan_joint_leg(k, pl, rows, (True, True), qa, qb, wall, np.random.default_rng(0),
                         params)  # fmt: skip
    assert res.reason is None and not res.guided and res.rrt is not None and res.rrt.success
    path = res.path
    assert path is not None
    np.testing.assert_array_equal(path[0], qa)
    np.testing.assert_array_equal(path[-1], qb)
    assert wall.clear(_dense(path, 1e-3)).all()
    assert k.model.within_limits(path).all()
    # the retract and approach are the guide's: FK of the first and last segments runs
    # straight up from and down to the welds
    tcp = pl.tcp_poses(k.fk(_dense(path[:2], 1e-3)))[:, :3, 3]
    assert _distance_to_polyline(tcp, rows[:2, :3]).max() < 1.5
    tcp = pl.tcp_poses(k.fk(_dense(path[-2:], 1e-3)))[:, :3, 3]
    assert _distance_to_polyline(tcp, rows[-2:, :3]).max() < 1.5
    again = plan_joint_leg(k, pl, rows, (True, True), qa, qb, wall, np.random.default_rng(0),
                           params)  # fmt: skip
    assert again.path is not None
    np.testing.assert_array_equal(again.path, path)  # deterministic under the seed


def test_a_blocked_approach_is_not_replanned(
    planned: tuple[Plan, Path],  # noqa: F811
    arm: object,
) -> None:
    p, _ = planned
    rows, qa, qb = _leg_inputs(p)
    k, pl = arm.kin, arm.placement  # type: ignore[attr-defined]
    wall = JointBox(qb, math.radians(0.5))  # the arm at the to-weld itself is blocked
    res = plan_joint_leg(k, pl, rows, (True, True), qa, qb, wall, np.random.default_rng(0))
    assert res.path is None and res.reason == AT_WELD and res.rrt is None
    limits = LimitsOnly(k.model.lower, k.model.upper)
    off = qb + np.radians([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # not the to-weld's pose
    res = plan_joint_leg(k, pl, rows, (True, True), qa, off, limits, np.random.default_rng(0))
    assert res.path is None and res.reason == MISMATCH
    # blocked just above the to-weld, on the approach: the approach is not replanned
    up = np.array([0.0, 0.0, 100.0])
    rows = np.array([rows[0], [*(rows[0, :3] + up), *rows[0, 3:]],
                     [*(rows[-1, :3] + up), *rows[-1, 3:]], rows[-1]])  # fmt: skip
    free = plan_joint_leg(k, pl, rows, (True, True), qa, qb, LimitsOnly(k.model.lower,
                          k.model.upper), np.random.default_rng(0))  # fmt: skip
    assert free.path is not None and len(free.path) >= 3
    above = free.path[-2]  # the top of the approach
    near = qb + 0.5 * (above - qb)
    wall = JointBox(near, 0.3 * float(np.abs(above - qb)[:3].max()))
    assert wall.clear(np.array([qa, qb, above])).all()
    res = plan_joint_leg(k, pl, rows, (True, True), qa, qb, wall, np.random.default_rng(0))
    assert res.path is None and res.reason == BLOCKED and res.rrt is None


def test_a_goal_in_another_configuration_is_replanned_between_retract_and_approach(
    planned: tuple[Plan, Path],  # noqa: F811
    arm: object,
) -> None:
    p, _ = planned
    rows, qa, qb = _leg_inputs(p)
    k, pl = arm.kin, arm.placement  # type: ignore[attr-defined]
    ik = k.ik(pl.flange_poses(np.array([_pose(rows[-1])])))
    sols = ik.q[0][ik.valid[0] & k.model.within_limits(np.nan_to_num(ik.q[0]), 0.05)]
    far = sols[np.abs(sols - qb).max(axis=1) > math.radians(30)]
    if not len(far):
        pytest.skip("no other configuration inside the limits at this weld")
    other = far[0]
    limits = LimitsOnly(k.model.lower, k.model.upper)
    res = plan_joint_leg(k, pl, rows, (True, True), qa, other, limits, np.random.default_rng(1))
    assert res.path is not None and not res.guided and res.rrt is not None
    np.testing.assert_array_equal(res.path[-1], other)
    np.testing.assert_array_equal(res.path[0], qa)


def _pose(row: np.ndarray) -> np.ndarray:
    from weldpath.robot.motion.legs import pose_matrices

    return pose_matrices(row[None])[0]


def test_leg_generators_depend_on_the_seed_and_the_leg(
    planned: tuple[Plan, Path],  # noqa: F811
) -> None:
    p, _ = planned
    a, b = p.legs[0], p.legs[1]
    assert leg_rng(0, a).random() == leg_rng(0, a).random()
    assert leg_rng(0, a).random() != leg_rng(1, a).random()
    assert leg_rng(0, a).random() != leg_rng(0, b).random()


def test_arm_legs_params_round_trip(tmp_path: Path) -> None:
    p = PlanParams.from_options(
        arm="kr210", arm_params={"legs": {"step_mm": 10.0, "iterations": 500}}
    )
    assert p.arm.legs == ArmLegParams(step_mm=10.0, iterations=500)
    (tmp_path / "c.toml").write_text(p.to_toml())
    assert "[arm.legs]" in p.to_toml()
    assert PlanParams.from_toml(tmp_path / "c.toml") == p
    assert PlanParams.from_dict(p.to_dict()) == p
    from weldpath.errors import InputError

    (tmp_path / "bad.toml").write_text('[arm]\nname = "kr210"\n[arm.legs]\nstep_m = 3\n')
    with pytest.raises(InputError, match=r"\[arm.legs\].*step_mm"):
        PlanParams.from_toml(tmp_path / "bad.toml")


def test_a_wall_in_the_part_needs_rrt_and_the_path_is_clear(
    planned: tuple[Plan, Path],  # noqa: F811
    arm: object,
) -> None:
    """A block of metal where the arm's wrist passes in the middle of a long leg: the guide
    is not clear, RRT-Connect goes round, and the whole joint path keeps the arm clearance
    from the block at samples 0.25 degrees apart (coal distances to the actual mesh)."""
    pytest.importorskip("coal")
    import trimesh

    from weldpath.robot.collision import ArmCollisionParams, ArmScene
    from weldpath.robot.motion.legs import GunRule

    p, _ = planned
    rows, qa, qb = _leg_inputs(p)
    rows = _detour(rows)
    out = rows[2, :3]  # the side point
    k, pl = arm.kin, arm.placement  # type: ignore[attr-defined]
    limits = LimitsOnly(k.model.lower, k.model.upper)
    free = plan_joint_leg(k, pl, rows, (True, True), qa, qb, limits, np.random.default_rng(0))
    assert free.path is not None
    dense = _dense(free.path)
    mid = dense[int(np.argmin(np.linalg.norm(pl.tcp_poses(k.fk(dense))[:, :3, 3] - out, axis=1)))]
    wrist = (pl.base @ k.model.joint_frames(mid)[4])[:3, 3]  # link 5 at the side point
    block = trimesh.creation.box(extents=(120.0, 120.0, 120.0))
    block.apply_translation(wrist)
    walls = ArmScene.build(
        k.model, pl.base, np.asarray(block.triangles), params=ArmCollisionParams()
    )
    rule = GunRule(walls, None)
    assert not all(rule.segment_clear(u, v).clear for u, v in itertools.pairwise(free.path))
    res = plan_joint_leg(k, pl, rows, (True, True), qa, qb, rule, np.random.default_rng(3))
    assert res.reason is None and not res.guided and res.rrt is not None
    path = res.path
    assert path is not None
    np.testing.assert_array_equal(path[0], qa)
    np.testing.assert_array_equal(path[-1], qb)
    d = walls.distances(_dense(path))
    assert d.arm.min() >= ArmCollisionParams().arm_clearance
    assert d.self_distance.min() >= ArmCollisionParams().self_clearance


def test_legs_from_and_to_home_end_at_the_home_position() -> None:
    """Without a workpiece (limits only, said so in the statistics): the home legs' joint
    paths run from the weld's axes to a joint vector whose TCP is at home."""
    from weldpath.inputs import Joint
    from weldpath.pipeline import plan as plan_job

    joints = [Joint(f"p{i}", np.array([1500.0 + 100 * i, 0.0, 500.0])) for i in range(3)]
    home = (1600.0, 300.0, 900.0)
    p = plan_job(None, joints, PlanParams(arm=ArmParams("r2000ic"), home=home))
    assert p.robot is not None and p.robot.unproven_legs == () and p.robot.home is not None
    assert p.statistics.arm is not None and p.statistics.arm.legs is not None
    assert p.statistics.arm.legs.collision_checked is False
    from weldpath.check import check_plan

    report = check_plan(p, check_meshes=False)
    assert report.ok, report.failures
    assert report.checked["robot_axes_paths"] == len(p.legs)
    arm = make_arm(ArmParams("r2000ic"), None)
    poses = _poses(p)
    ends = [leg for leg in p.legs if "home" in (leg.from_id, leg.to_id)]
    assert len(ends) == 2
    for leg in p.legs:
        assert leg.axes_path is not None and leg.motion_s is not None
        for row, jid in ((0, leg.from_id), (-1, leg.to_id)):
            q = leg.axes_path[row]
            if jid == "home":
                tcp = arm.placement.tcp_poses(arm.kin.fk(np.radians(q)))
                np.testing.assert_allclose(tcp[:3, 3], home, atol=1e-6)
                np.testing.assert_array_equal(q, p.robot.home)  # both home legs meet there
            else:
                np.testing.assert_array_equal(q, poses[jid].axes)  # type: ignore[attr-defined]


def test_objective_time_with_a_robot_sequences_on_arm_time_bounds(scene: Path) -> None:  # noqa: F811
    """``--objective time`` with a robot: the order minimises the arm's time lower bounds
    (brute force over the four welds' orders), the recorded bound is below the arm's summed
    motion times, and the plan passes its check."""
    from tests.pipeline.scenes import quick_legs

    import weldpath
    from weldpath.check import check_plan
    from weldpath.inputs import load_workpiece
    from weldpath.pipeline import plan as plan_job
    from weldpath.pipeline.arm_legs import arm_time_matrix

    params = PlanParams(legs=quick_legs(), arm=ArmParams("kr210", base=BASE),
                        skip_unreachable=True, objective="time")  # fmt: skip
    work = load_workpiece([scene / "flange.stl"])
    p = plan_job(work, weldpath.read_joints(scene / "joints.csv"), params)
    assert p.statistics.arm is not None
    legs = p.statistics.arm.legs
    assert legs is not None and legs.unproven == 0
    assert legs.objective_bound_s is not None
    assert 0 < legs.objective_bound_s <= legs.motion_s + 1e-9
    assert p.objective is not None and p.objective.name == "time"
    assert check_plan(p).ok, check_plan(p).failures
    # brute force: no order of the four welds has a smaller sum of arm time bounds
    arm = make_arm(ArmParams("kr210", base=BASE), None)
    from weldpath.pipeline.arm import torch_normals, torch_reach

    ids = sorted(p.sequence)
    pos = np.array([p.joint(j).position for j in ids])
    virt = np.array([p.joint(j).virtual for j in ids])
    normals = torch_normals(ids, pos, [p.joint(j).normal for j in ids], virt, None)
    torch_reach(arm, ids, pos, normals)
    t = arm_time_matrix(arm, ids)
    idx = {j: k for k, j in enumerate(ids)}

    def cost(order: tuple[str, ...]) -> float:
        return float(sum(t[idx[a], idx[b]] for a, b in itertools.pairwise(order)))

    best = min(cost(o) for o in itertools.permutations(ids))
    assert cost(p.sequence) == pytest.approx(best)
    assert legs.objective_bound_s == pytest.approx(best)


def test_a_guide_out_of_reach_in_the_middle_is_bridged_by_rrt(
    planned: tuple[Plan, Path],  # noqa: F811
    arm: object,
) -> None:
    """An IK gap: the TCP path leaves the arm's reach between the welds; the guide is
    followed from both ends as far as IK goes and RRT-Connect joins the two."""
    p, _ = planned
    rows, qa, qb = _leg_inputs(p)
    up, far = np.array([0.0, 0.0, 300.0]), np.array([0.0, 4000.0, 300.0])
    rows = np.array([rows[0], [*(rows[0, :3] + up), *rows[0, 3:]], [*far, *rows[0, 3:]],
                     [*(rows[-1, :3] + up), *rows[-1, 3:]], rows[-1]])  # fmt: skip
    k, pl = arm.kin, arm.placement  # type: ignore[attr-defined]
    limits = LimitsOnly(k.model.lower, k.model.upper)
    res = plan_joint_leg(k, pl, rows, (True, True), qa, qb, limits, np.random.default_rng(2))
    assert res.reason is None and not res.guided and res.rrt is not None and res.rrt.success
    assert res.path is not None
    np.testing.assert_array_equal(res.path[0], qa)
    np.testing.assert_array_equal(res.path[-1], qb)
    assert k.model.within_limits(res.path).all()
