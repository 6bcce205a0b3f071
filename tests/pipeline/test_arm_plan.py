"""The robot arm in a plan (issue 16): planned, written with its URDF, checked, tampering caught.

The scene: the flange of the gun plan tests, 60 mm wide here (the box section's wall 30 mm
from the welds, so the point torch's body, 15 mm round, clears it), five welds along it from
y = -90 to 90 mm. The KUKA KR 210 stands 2,590 mm along -y and
600 mm below: it reaches the first four welds with the 300 mm point torch and not the last
(about 20 mm beyond its reach at every turn of the tool).
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
from tests.cli.helpers import run_cli
from tests.environment.test_gun_access import flange_scene, triangles
from tests.pipeline.scenes import quick_legs

import weldpath
from weldpath.check import CheckReport, check_plan
from weldpath.check.arm import check_arm, frame_matrix
from weldpath.errors import PlanFileError
from weldpath.inputs import load_workpiece
from weldpath.inputs.gun.model import matrix_of_quaternion
from weldpath.inputs.robot import load_robot
from weldpath.model.plan import REASON_OUT_OF_REACH, Plan, Unreachable
from weldpath.pipeline import plan as plan_job
from weldpath.pipeline.arm import ArmParams
from weldpath.pipeline.config import PlanParams
from weldpath.robot.configuration import arm_labels
from weldpath.robot.motion.params import ArmLegParams

WELDS_Y = (-90.0, -45.0, 0.0, 45.0, 90.0)
BASE = (0.0, -2590.0, -600.0, 0.0)


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("armscene")
    tri = triangles(flange_scene(width=60.0, wall=50.0, length=150.0, depth=100.0))
    trimesh.Trimesh(**trimesh.triangles.to_kwargs(tri), process=False).export(folder / "flange.stl")
    rows = [f"w{i},0,{y},0,0,0,1" for i, y in enumerate(WELDS_Y)]
    (folder / "joints.csv").write_text("id,x,y,z,nx,ny,nz\n" + "\n".join(rows) + "\n")
    return folder


@pytest.fixture(scope="module")
def planned(scene: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Plan, Path]:
    params = PlanParams(legs=quick_legs(), arm=ArmParams("kr210", base=BASE), skip_unreachable=True)
    work = load_workpiece([scene / "flange.stl"])
    p = plan_job(work, weldpath.read_joints(scene / "joints.csv"), params)
    out = tmp_path_factory.mktemp("armplan")
    path = weldpath.write_plan(p, out / "plan.json")
    return weldpath.load_plan(path), path


def _failures(plan: Plan, check: str) -> list[str]:
    return [f.message for f in check_plan(plan).failures if f.check == check]


def test_the_arm_reaches_four_welds_and_not_the_last(planned: tuple[Plan, Path]) -> None:
    p, path = planned
    assert sorted(p.sequence) == ["w0", "w1", "w2", "w3"]
    assert [(u.id, u.reason) for u in p.unreachable] == [("w4", REASON_OUT_OF_REACH)]
    report = check_plan(p)
    assert report.ok, report.failures
    assert report.checked["robot_axes"] == 4
    assert report.checked["robot_unreachable_rederived"] == 1
    data = json.loads(path.read_text())
    robot = data["robot"]
    assert robot["name"] == "kr210" and robot["urdf"]["file"] == "robot/kr210.urdf"
    assert robot["base_link"] == "base_link" and robot["flange"] == "tool0"
    assert robot["base"] == [0.0, -2590.0, -600.0, 1.0, 0.0, 0.0, 0.0]
    assert robot["tool"] == [0.0, 0.0, 300.0, 1.0, 0.0, 0.0, 0.0] and robot["gun_mount"] is None
    assert (path.parent / "robot" / "meshes" / "link_1.stl").is_file()
    welded = [q for q in data["poses"] if q["id"] in p.sequence]
    assert all(
        len(q["axes"]) == 6 and set(q["configuration"]) == {"branch", "abb", "kuka", "fanuc"}
        for q in welded
    )
    assert "axes" not in next(q for q in data["poses"] if q["id"] == "w4")
    stats = data["statistics"]["arm"]
    assert stats["robot"] == "kr210" and stats["ik"] == "opw" and stats["welds"] == 4
    assert stats["flips"] == 0  # four welds side by side: one posture


def test_the_axes_reproduce_the_weld_poses_from_the_copied_urdf(planned: tuple[Plan, Path]) -> None:
    """Independent of the check: the URDF beside the plan, its FK, the recorded frames."""
    p, path = planned
    model = load_robot(path.parent / "robot" / "kr210.urdf")
    base = frame_matrix(np.array([0.0, -2590.0, -600.0, 1.0, 0.0, 0.0, 0.0]))
    tool = np.eye(4)
    tool[2, 3] = 300.0
    for pose in p.poses:
        if pose.id not in p.sequence:
            continue
        assert pose.axes is not None
        q = np.radians(pose.axes)
        t = base @ model.fk(q) @ tool
        np.testing.assert_allclose(t[:3, 3], pose.position, atol=1e-6)
        np.testing.assert_allclose(t[:3, :3], matrix_of_quaternion(pose.quaternion), atol=1e-9)
        np.testing.assert_allclose(t[:3, 2], -pose.normal, atol=1e-9)  # into the sheet
        assert model.within_limits(q, math.radians(2.0))
        assert pose.configuration == arm_labels(model, q)[0].as_dict()


def _with_axes(p: Plan, jid: str, axes: np.ndarray) -> Plan:
    poses = [dataclasses.replace(q, axes=axes) if q.id == jid else q for q in p.poses]
    return dataclasses.replace(p, poses=tuple(poses))


def test_an_axes_vector_changed_by_one_degree_fails(planned: tuple[Plan, Path]) -> None:
    p, _ = planned
    jid = p.sequence[1]
    pose = next(q for q in p.poses if q.id == jid)
    assert pose.axes is not None
    for k in range(6):
        axes = pose.axes.copy()
        axes[k] += 1.0
        messages = _failures(_with_axes(p, jid, axes), "robot")
        assert any(jid in m and "from the weld pose" in m for m in messages), (k, messages)


def test_an_axis_beyond_its_limit_fails(planned: tuple[Plan, Path]) -> None:
    p, path = planned
    jid = p.sequence[0]
    pose = next(q for q in p.poses if q.id == jid)
    assert pose.axes is not None
    model = load_robot(path.parent / "robot" / "kr210.urdf")
    axes = pose.axes.copy()
    axes[0] = math.degrees(model.upper[0]) + 0.5
    messages = _failures(_with_axes(p, jid, axes), "robot")
    assert any("axis 1" in m and "beyond its limits" in m for m in messages), messages


def test_a_wrong_configuration_fails(planned: tuple[Plan, Path]) -> None:
    p, _ = planned
    jid = p.sequence[0]
    poses = [
        dataclasses.replace(q, configuration={**(q.configuration or {}), "fanuc": "F D B, 0, 0, 0"})
        if q.id == jid
        else q
        for q in p.poses
    ]
    messages = _failures(dataclasses.replace(p, poses=tuple(poses)), "robot")
    assert any(jid in m and "configuration" in m for m in messages), messages


def test_a_changed_urdf_fails(planned: tuple[Plan, Path]) -> None:
    _, path = planned
    folder = path.parent.with_name(path.parent.name + "-tampered")
    shutil.copytree(path.parent, folder)
    urdf = folder / "robot" / "kr210.urdf"
    urdf.write_text(urdf.read_text().replace('lower="', 'lower="-0.1', 1))
    messages = _failures(weldpath.load_plan(folder / "plan.json"), "robot")
    assert any("sha256" in m for m in messages), messages


def test_a_reachable_weld_called_out_of_reach_fails(planned: tuple[Plan, Path]) -> None:
    p, _ = planned
    jid = p.sequence[-1]
    fake = dataclasses.replace(
        p, unreachable=(*p.unreachable, Unreachable(jid, REASON_OUT_OF_REACH))
    )
    report = CheckReport()
    check_arm(fake, None, report)
    assert any(f.check == "unreachable" and jid in f.message for f in report.failures)
    assert not any("w4" in f.message for f in report.failures)  # the real one holds


def test_arm_params_round_trip(tmp_path: Path) -> None:
    p = PlanParams.from_options(
        arm="irb6700", arm_params={"base": (1.0, 2.0, 3.0, 90.0), "margin": 3.0}
    )
    assert p.arm.name == "irb6700" and p.arm.base == (1.0, 2.0, 3.0, 90.0)
    assert p.arm.reach.margin == 3.0
    assert PlanParams.from_dict(p.to_dict()) == p
    (tmp_path / "c.toml").write_text(p.to_toml())
    assert PlanParams.from_toml(tmp_path / "c.toml") == p
    assert "arm" not in PlanParams().to_dict()  # plans without a robot are unchanged
    with pytest.raises(weldpath.errors.WeldpathError, match="base"):
        PlanParams.from_options(arm="kr210", arm_params={"base": (1.0, 2.0)})
    (tmp_path / "bad.toml").write_text('[arm]\nname = "kr210"\nmargn = 3\n')
    with pytest.raises(weldpath.errors.InputError, match=r"\[arm\].*margin"):
        PlanParams.from_toml(tmp_path / "bad.toml")


def test_plan_cli_with_a_robot(scene: Path, tmp_path: Path) -> None:
    args: list[str | Path] = [
        "plan",
        "--mesh",
        scene / "flange.stl",
        "--joints",
        scene / "joints.csv",
    ]
    args += ["--robot", "kr210", "--robot-base", ",".join(str(v) for v in BASE), "--no-cache"]
    r = run_cli(*args, "--skip-unreachable", "--no-figures", "--out", tmp_path / "out", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["unreachable"] == [{"id": "w4", "reason": REASON_OUT_OF_REACH}]
    assert (tmp_path / "out" / "robot" / "kr210.urdf").is_file()
    assert run_cli("check", tmp_path / "out" / "plan.json").returncode == 0
    again = run_cli(*args, "--skip-unreachable", "--no-figures", "--out", tmp_path / "out")
    assert again.returncode == 0, again.stderr  # (robot/ replaced as a whole)
    assert run_cli("check", tmp_path / "out" / "plan.json").returncode == 0
    plain = run_cli(*args[:5], "--no-cache", "--no-figures", "--out", tmp_path / "out")
    assert plain.returncode == 0, plain.stderr  # a plan without a robot: robot/ is stale
    assert not (tmp_path / "out" / "robot").exists()
    r = run_cli(*args, "--out", tmp_path / "strict")
    assert r.returncode == 2 and "w4" in r.stderr and "reach" in r.stderr, r.stderr
    r = run_cli(*args[:-5], "--robot", "kr210", "--robot-base", "1,2", "--out", tmp_path / "x")
    assert r.returncode == 2 and "x,y,z,rz" in r.stderr, r.stderr
    r = run_cli(*args[:-5], "--robot", "no-such.urdf", "--out", tmp_path / "y")
    assert r.returncode == 2 and "no-such.urdf" in r.stderr, r.stderr
    r = run_cli(*args[:-5], "--robot-base", "1,2,3,4", "--out", tmp_path / "z")
    assert r.returncode == 2 and "give --robot" in r.stderr, r.stderr


def test_a_robot_without_meshes() -> None:
    """Pure sequencing of weld points with an arm: every served weld gets its axes; a weld
    2 m further away is out of reach; the plan passes its check."""
    from weldpath.inputs import Joint

    joints = [Joint(f"p{i}", np.array([1500.0 + 100 * i, 0.0, 500.0])) for i in range(4)]
    joints.append(Joint("far", np.array([4000.0, 0.0, 500.0])))
    params = PlanParams(arm=ArmParams("r2000ic"), skip_unreachable=True)
    p = plan_job(None, joints, params)
    assert sorted(p.sequence) == ["p0", "p1", "p2", "p3"]
    assert [(u.id, u.reason) for u in p.unreachable] == [("far", REASON_OUT_OF_REACH)]
    assert all(q.axes is not None for q in p.poses if q.id != "far")
    report = check_plan(p, check_meshes=False)
    assert report.ok, report.failures
    assert report.checked["robot_axes"] == 4


def test_a_gun_on_the_arm(scene: Path, tmp_path: Path) -> None:
    """The C-gun on the KR 210's flange: the weld poses are the arm's and the gun's, the
    wall weld stays the gun's unreachable, the check passes and the frames agree."""
    pytest.importorskip("coal")
    from weldpath.environment.gun_access import rotation_angle_deg
    from weldpath.model.plan import REASON_GUN
    from weldpath.pipeline.gun import GunParams

    rows = (scene / "joints.csv").read_text() + "wall,-12.5,0,-25,1,0,0\n"
    (tmp_path / "joints.csv").write_text(rows)
    params = PlanParams(
        legs=quick_legs(),
        gun=GunParams("c-gun"),
        # (no RRT search to speak of: the legs the guide cannot follow stay unproven, quickly;
        # RRT-Connect on the arm has tests of its own in tests/pipeline/test_arm_legs.py)
        arm=ArmParams(
            "kr210",
            base=(-1400.0, 0.0, -600.0, 0.0),
            legs=ArmLegParams(iterations=1, time_s=0.5),
        ),
        skip_unreachable=True,
    )
    work = load_workpiece([scene / "flange.stl"])
    p = plan_job(work, weldpath.read_joints(tmp_path / "joints.csv"), params)
    path = weldpath.write_plan(p, tmp_path / "out" / "plan.json")
    p = weldpath.load_plan(path)
    assert sorted(p.sequence) == [f"w{i}" for i in range(len(WELDS_Y))]
    assert [(u.id, u.reason) for u in p.unreachable] == [("wall", REASON_GUN)]
    report = check_plan(p)
    assert report.ok, report.failures
    assert p.robot is not None and p.robot.gun_mount is not None and p.gun is not None
    tool = frame_matrix(p.robot.gun_mount) @ frame_matrix(p.gun.tcp)
    np.testing.assert_allclose(tool, frame_matrix(p.robot.tool), atol=1e-9)
    # the flange's z runs along the gun's -x (its back, 540 mm behind the TCP)
    np.testing.assert_allclose(frame_matrix(p.robot.tool)[:3, 0], [0.0, 0.0, -1.0], atol=1e-12)
    assert p.robot.tool[2] == pytest.approx(540.0)
    welds = {w.id: w for w in p.gun.welds}
    for pose in p.poses:
        if pose.id in welds:
            assert pose.axes is not None and pose.configuration is not None
    # the joint-space legs: proven against the arm's collision scene (the check above proved
    # them again), from axes to axes; the guided ones with their rows on the gun's TCP path
    # (those RRT-Connect joined leave it where the guide failed); a leg not proven is listed
    arm = p.statistics.arm
    assert arm is not None and arm.legs is not None and arm.legs.collision_checked
    # the arm's turn continuity: each weld takes the served turn nearest the previous weld's
    # pose, so the gun turns little between neighbours on the flange and every leg is proven
    # (nearest the gun's own choice instead: turns of 170 degrees at w0 -> w1 and w3 -> w4,
    # and those two legs unproven)
    rot = {q.id: matrix_of_quaternion(q.quaternion) for q in p.poses}
    for a, b in zip(p.sequence, p.sequence[1:]):
        assert rotation_angle_deg(rot[a], rot[b][None])[0] <= 20.0, (a, b)
    assert p.robot.unproven_legs == ()
    on_guide = 0
    model = load_robot("kr210")
    axes = {q.id: q.axes for q in p.poses if q.axes is not None}
    for k, leg in enumerate(p.legs):
        if k in p.robot.unproven_legs:
            assert leg.axes_path is None and leg.motion_s is None
            continue
        assert leg.axes_path is not None and leg.tcp_poses is not None and leg.motion_s
        np.testing.assert_array_equal(leg.axes_path[0], axes[leg.from_id])
        np.testing.assert_array_equal(leg.axes_path[-1], axes[leg.to_id])
        fk = frame_matrix(p.robot.base) @ model.fk(np.radians(leg.axes_path)) @ tool
        gap = [
            min(_to_segment(x, a, b) for a, b in zip(leg.tcp_poses[:-1, :3], leg.tcp_poses[1:, :3]))
            for x in fk[:, :3, 3]
        ]
        on_guide += max(gap) < 1e-6
    assert on_guide >= arm.legs.guided > 0
    assert arm.legs.guided + arm.legs.rrt + arm.legs.unproven == len(p.legs)
    # here the gun search's own choice (rotation 170 at w0) is not one the arm serves: the
    # arm's turn is the weld pose, and the check above proved the whole gun clear there
    from weldpath.environment.gun_access import gun_access, prepare_gun_scene
    from weldpath.inputs.gun import get_gun

    gun = get_gun("c-gun")
    gun_scene = prepare_gun_scene(gun, work.triangles, None, ["flange"])
    acc = gun_access(
        gun_scene,
        ["w0"],
        np.array([[0.0, WELDS_Y[0], 0.0]]),
        np.array([[0, 0, 1.0]]),
        params.gun.access,
        gun=gun,
    )[0]
    assert acc.pose is not None
    w0 = next(q for q in p.poses if q.id == "w0")
    turned = matrix_of_quaternion(w0.quaternion)
    assert np.abs(turned - acc.pose[:3, :3]).max() > 0.1
    np.testing.assert_allclose(turned[:, 2], acc.pose[:3, 2], atol=1e-9)  # same electrode axis


def _to_segment(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    t = float(np.clip((x - a) @ d / max(float(d @ d), 1e-18), 0.0, 1.0))
    return float(np.linalg.norm(x - (a + t * d)))


def test_a_users_urdf_is_copied_with_its_meshes(scene: Path, tmp_path: Path) -> None:
    """``--robot FILE.urdf``: the URDF and the meshes it names relatively go into robot/
    beside the plan; the copy loads and checks on its own, the original may go away."""
    from weldpath.inputs.robot import write_robot

    write_robot("irb6700", tmp_path / "cell")
    params = PlanParams(
        legs=quick_legs(),
        arm=ArmParams(str(tmp_path / "cell" / "irb6700.urdf"), base=(0.0, -2400.0, -600.0, 0.0)),
        skip_unreachable=True,
    )
    work = load_workpiece([scene / "flange.stl"])
    p = plan_job(work, weldpath.read_joints(scene / "joints.csv"), params)
    path = weldpath.write_plan(p, tmp_path / "out" / "plan.json")
    shutil.rmtree(tmp_path / "cell")
    copied = sorted(f.relative_to(path.parent).as_posix() for f in path.parent.rglob("*.stl"))
    assert copied == [
        f"robot/meshes/{n}.stl" for n in ("base_link", *[f"link_{i}" for i in range(1, 7)])
    ]
    assert (path.parent / "robot" / "limits.toml").is_file()
    loaded = weldpath.load_plan(path)
    assert loaded.robot is not None and loaded.robot.urdf.path.endswith("robot/irb6700.urdf")
    report = check_plan(loaded)
    assert report.ok, report.failures
    assert report.checked["robot_axes"] == len(loaded.sequence) > 0


def test_home_axes_paths_and_motion_times_round_trip(
    planned: tuple[Plan, Path], tmp_path: Path
) -> None:
    """The arm's home, unproven legs and every leg's ``axes_path``/``motion_s`` are read back
    as written; a malformed ``axes_path`` is refused with the leg named."""
    plan, _ = planned
    assert plan.robot is not None
    home = np.array([0.0, -90.0, 90.0, 0.0, 45.0, 0.0])
    path = np.array([[0.0, -90.0, 90.0, 0.0, 45.0, 0.0], [1.5, -80.0, 85.0, 2.0, 40.0, -3.0]])
    legs = list(plan.legs)
    legs[0] = dataclasses.replace(legs[0], axes_path=path, motion_s=1.25)
    legs[1] = dataclasses.replace(legs[1], axes_path=None, motion_s=None)  # (an unproven leg)
    robot = dataclasses.replace(plan.robot, home=home, unproven_legs=(1,))
    changed = dataclasses.replace(plan, legs=tuple(legs), robot=robot)
    back = weldpath.load_plan(weldpath.write_plan(changed, tmp_path / "plan.json"))
    assert back.robot is not None
    np.testing.assert_array_equal(back.robot.home, home)
    assert back.robot.unproven_legs == (1,)
    np.testing.assert_array_equal(back.legs[0].axes_path, path)
    assert back.legs[0].motion_s == 1.25
    assert back.legs[1].axes_path is None
    data = json.loads((tmp_path / "plan.json").read_text())
    data["legs"][0]["axes_path"] = [[0.0] * 5, [0.0] * 6]
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(PlanFileError, match=r"legs\[0\]\.axes_path\[0\]"):
        weldpath.load_plan(tmp_path / "bad.json")


def test_a_weld_whose_approach_the_arm_cannot_follow_is_listed(
    scene: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The C-gun on the arm, with the arm's guide along the straight approach refused at w2
    (every configuration, every pose): w2 is not welded but listed as ``approach move not
    clear``; the others are welded and the check passes."""
    pytest.importorskip("coal")
    import weldpath.robot.motion.legs as motion
    from weldpath.model.plan import REASON_APPROACH
    from weldpath.pipeline.gun import GunParams

    real = motion.plan_joint_leg
    w2 = np.array([0.0, WELDS_Y[2], 0.0])
    refused: list[int] = []

    def no_approach_at_w2(kin: object, placement: object, rows: np.ndarray, *a: object) -> object:
        free_end = a[2] is None  # (q_goal: the reach's approach test follows a free end)
        if free_end and np.allclose(np.asarray(rows)[0, :3], w2):
            refused.append(1)
            return motion.JointLeg(None, motion.BLOCKED, False, None, 0)
        return real(kin, placement, rows, *a)  # type: ignore[arg-type]

    monkeypatch.setattr(motion, "plan_joint_leg", no_approach_at_w2)
    # (the joint-space legs with next to no RRT search, as in test_a_gun_on_the_arm)
    legs = ArmLegParams(iterations=1, time_s=0.5)
    arm = ArmParams("kr210", base=(-1400.0, 0.0, -600.0, 0.0), legs=legs)
    params = PlanParams(legs=quick_legs(), gun=GunParams("c-gun"), arm=arm)
    work = load_workpiece([scene / "flange.stl"])
    joints = weldpath.read_joints(scene / "joints.csv")
    p = plan_job(work, joints, dataclasses.replace(params, skip_unreachable=True))
    monkeypatch.undo()
    assert refused
    assert [(u.id, u.reason) for u in p.unreachable] == [("w2", REASON_APPROACH)]
    assert sorted(p.sequence) == ["w0", "w1", "w3", "w4"]
    assert p.robot is not None
    for k, leg in enumerate(p.legs):  # (the guide follows every retract and approach)
        assert leg.axes_path is not None or k in p.robot.unproven_legs
    report = check_plan(p)
    assert report.ok, report.failures


def test_the_joint_space_legs_do_not_depend_on_the_workers(scene: Path) -> None:
    """The arm's legs planned in this process and in two forked ones: the same joint paths,
    bit for bit (each leg's search is seeded by the run's seed and the leg alone)."""
    work = load_workpiece([scene / "flange.stl"])
    joints = weldpath.read_joints(scene / "joints.csv")
    paths = []
    for workers in (1, 2):
        arm = ArmParams("kr210", base=BASE, legs=ArmLegParams(workers=workers))
        p = plan_job(work, joints, PlanParams(legs=quick_legs(), arm=arm, skip_unreachable=True))
        assert p.robot is not None and len(p.legs) >= 2
        paths.append([leg.axes_path for leg in p.legs])
    one, two = paths
    assert len(one) == len(two)
    for a, b in zip(one, two):
        assert (a is None) == (b is None)
        if a is not None and b is not None:
            np.testing.assert_array_equal(a, b)
    assert any(a is not None for a in one)
