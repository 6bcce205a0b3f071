"""Programs of a plan with a robot arm (issue 16): every format read back by its strict reader
(RAPID also by rapidchecker's grammar), the joint targets checked by the URDF's forward
kinematics against the program's own Cartesian targets, tool and frame, and the refusals."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from tests.cli.helpers import run_cli
from tests.outputs.arm_plans import BASE, TOOL, arm_plan, frame
from tests.outputs.readers import (
    ArmProgramRead,
    Pose,
    read_csv,
    read_krl_arm,
    read_krl_files,
    read_rapid_arm,
    read_rapid_files,
    read_tp_arm,
    read_tp_files,
)

import weldpath
from weldpath.errors import ParameterError, PlanFileError, PlanVerificationError
from weldpath.inputs.robot import RobotModel, load_robot
from weldpath.model.plan import Plan
from weldpath.outputs.export import ExportOptions, Frame, render_plan
from weldpath.robot.rotations import quaternion_to_matrix

rapidchecker = pytest.importorskip("rapidchecker.check")


@pytest.fixture(scope="module")
def plan() -> Plan:
    return arm_plan()


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return load_robot("kr210")


ROBOTS = ["kr210", "irb6700", "r2000ic"]


@cache
def _robot_plan(robot: str) -> Plan:
    return arm_plan(robot=robot)


def _matrix(pose: Pose) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = pose[1], pose[0]
    return t


def _base_in_part() -> np.ndarray:
    return frame(BASE)


def _leg_targets(plan: Plan) -> list[list[np.ndarray]]:
    """Per leg, the axes_path rows the program must move through as joint targets: after the
    retract (row 2 of a leg from a weld, row 1 from home) up to the approach point (the
    second-last row; home: the last)."""
    out = []
    for leg in plan.legs:
        assert leg.axes_path is not None
        rows = list(leg.axes_path)
        lo = 1 if leg.from_id == "home" else 2
        hi = len(rows) if leg.to_id == "home" else len(rows) - 1
        out.append(rows[lo:hi])
    return out


def _check_common(
    plan: Plan,
    got: ArmProgramRead,
    kinds: dict[str, str],
    tcp_of: Callable[[np.ndarray], np.ndarray],
    tol: float = 1e-3,
) -> None:
    """What every format must say: the part frame is robot.base's inverse, the welds' poses,
    the joint targets in path order, home first and last, and every joint target right before
    a weld's linear approach puts the TCP (by FK with the program's tool) on the program's
    approach target with the weld's orientation."""
    np.testing.assert_allclose(_matrix(got.frame), np.linalg.inv(_base_in_part()), atol=1e-6)
    jmove, lmove, spot = kinds["joint"], kinds["linear"], kinds["spot"]
    seq = [(k, t) for k, t, _ in got.moves if k != "weld"]
    assert seq[0] == (jmove, kinds["home"]) and seq[-1] == (jmove, kinds["home"])
    assert plan.robot is not None and plan.robot.home is not None
    home = plan.robot.home
    np.testing.assert_allclose(got.joints[kinds["home"]], home, atol=1e-3)
    # the joint targets between the welds are the axes paths' rows, in order
    rows = [got.joints[t] for k, t in seq if k == jmove and t != kinds["home"]]
    want = [r for leg in _leg_targets(plan) for r in leg if not np.allclose(r, home)]
    assert len(rows) == len(want)
    np.testing.assert_allclose(np.array(rows), np.array(want), atol=1e-3)
    # welds: linear in at the slow speed, out linearly, in sequence order
    spots = [t for k, t in seq if k == spot]
    assert len(spots) == len(plan.sequence)
    for jid, name in zip(plan.sequence, spots, strict=True):
        pose = plan.pose(jid)
        pos, rot, _ = got.targets[name]
        np.testing.assert_allclose(pos, pose.position, atol=0.01)
        np.testing.assert_allclose(rot, quaternion_to_matrix(pose.quaternion), atol=1e-6)
        i = seq.index((spot, name))
        assert seq[i - 1][0] == jmove and seq[i + 1][0] == lmove, seq[i - 1 : i + 2]
        approach = got.targets[seq[i + 1][1]]
        joint = plan.joint(jid)
        assert joint.approach is not None
        np.testing.assert_allclose(approach[0], joint.approach, atol=0.01)
        np.testing.assert_allclose(approach[1], rot, atol=1e-6)  # the point torch: held
        # and the plan's weld axes by FK with the program's tool: the program's weld target
        assert pose.axes is not None
        weld_t = tcp_of(pose.axes)
        want_w = _matrix(got.frame) @ _matrix((pos, rot))
        np.testing.assert_allclose(weld_t[:3, 3], want_w[:3, 3], atol=tol)
        np.testing.assert_allclose(weld_t[:3, :3], want_w[:3, :3], atol=1e-6)
        # FK of the joint target before the approach = the approach target (robot base)
        tcp = tcp_of(got.joints[seq[i - 1][1]])
        want_t = _matrix(got.frame) @ _matrix((approach[0], approach[1]))
        np.testing.assert_allclose(tcp[:3, 3], want_t[:3, 3], atol=tol)
        np.testing.assert_allclose(tcp[:3, :3], want_t[:3, :3], atol=tol * 1e-3)


def _speeds(got: ArmProgramRead, spot: str, retract: str) -> None:
    into = {v for k, _, v in got.moves if k == spot}
    out = {v for k, _, v in got.moves if k == retract and v > 0}
    assert into == {200.0} and out == {500.0}


@pytest.mark.parametrize("robot", ROBOTS)
def test_rapid(robot: str) -> None:
    plan, model = _robot_plan(robot), load_robot(robot)
    (text,) = render_plan(plan, "rapid").values()
    assert rapidchecker.check_format(text) == [], text
    got = read_rapid_arm(text)
    np.testing.assert_allclose(got.tool[0], TOOL[:3], atol=1e-6)
    np.testing.assert_allclose(got.tool[1], quaternion_to_matrix(TOOL[3:]), atol=1e-9)
    np.testing.assert_allclose(got.cog, TOOL[:3] / 2)

    def tcp(axes: np.ndarray) -> np.ndarray:
        return model.fk(np.radians(axes)) @ _matrix(got.tool)

    _check_common(
        plan, got, {"joint": "MoveAbsJ", "linear": "MoveL", "spot": "SpotL", "home": "jHome"}, tcp
    )
    _speeds(got, "SpotL", "MoveL")
    for jid, name in zip(plan.sequence, [t for k, t, _ in got.moves if k == "SpotL"], strict=True):
        conf = plan.pose(jid).configuration
        assert conf is not None and got.targets[name][2] == conf["abb"]
    assert "Welds left out (1): w9 (out of reach)." in text


def test_rapid_grammar_catches_a_broken_module(plan: Plan) -> None:
    """rapidchecker is a real check: the same module with one move's argument dropped fails."""
    (text,) = render_plan(plan, "rapid").values()
    broken = text.replace("MoveAbsJ jHome,vWeldpath,fine,", "MoveAbsJ jHome,,fine,", 1)
    assert rapidchecker.check_format(broken) != []


@pytest.mark.parametrize("robot", ROBOTS)
def test_krl(robot: str) -> None:
    plan = _robot_plan(robot)
    files = render_plan(plan, "krl", ExportOptions(name="cell7"))
    got = read_krl_arm(files["cell7.src"], files["cell7.dat"])
    # TOOL_DATA is relative to the URDF's flange link (x out: KUKA's FLANGE frame)
    r = plan.robot
    assert r is not None
    flange = load_robot(r.urdf.path, flange="flange", base_link=r.base_link)

    def tcp(axes: np.ndarray) -> np.ndarray:
        return flange.fk(np.radians(axes)) @ _matrix(got.tool)

    _check_common(
        plan, got, {"joint": "PTP", "linear": "LIN", "spot": "SPOT", "home": "XjHome"}, tcp
    )
    welds = [s for k, s, _ in got.moves if k == "weld"]
    assert welds == [f"SPOT_WELD({n})" for n in range(1, len(plan.sequence) + 1)]
    lins = [t for k, t, _ in got.moves if k == "SPOT"]
    for jid, name in zip(plan.sequence, lins, strict=True):
        conf = plan.pose(jid).configuration
        assert conf is not None and got.targets[name][2] == conf["kuka"]
    _speeds(got, "SPOT", "LIN")
    assert got.mass > 0


@pytest.mark.parametrize("robot", ROBOTS)
def test_tp(robot: str) -> None:
    plan, model = _robot_plan(robot), load_robot(robot)
    (text,) = render_plan(plan, "tp").values()
    got = read_tp_arm(text)
    np.testing.assert_allclose(got.tool[0], TOOL[:3], atol=1e-3)
    np.testing.assert_allclose(got.tool[1], quaternion_to_matrix(TOOL[3:]), atol=1e-6)
    # joint representation: J3 as the controller counts it (URDF J3 - J2)
    got.joints = {k: v + np.array([0, 0, v[1], 0, 0, 0]) for k, v in got.joints.items()}

    def tcp(axes: np.ndarray) -> np.ndarray:
        return model.fk(np.radians(axes)) @ _matrix(got.tool)

    # positions are in UF 0 (the robot base): put them back into the part frame
    to_part = _base_in_part()
    got.targets = {
        k: (to_part[:3, :3] @ p + to_part[:3, 3], to_part[:3, :3] @ rot, c)
        for k, (p, rot, c) in got.targets.items()
    }
    got.frame = (-to_part[:3, :3].T @ to_part[:3, 3], to_part[:3, :3].T)
    # (J1-J6 with 3 decimals, as the controller writes them: 0.001 deg is 0.05 mm at 2.7 m)
    kinds = {"joint": "J", "linear": "L", "spot": "SPOT", "home": "jHome"}
    _check_common(plan, got, kinds, tcp, tol=0.1)
    _speeds(got, "SPOT", "L")
    spots = [t for k, t, _ in got.moves if k == "SPOT"]
    for jid, name in zip(plan.sequence, spots, strict=True):
        conf = plan.pose(jid).configuration
        assert conf is not None and got.targets[name][2] == conf["fanuc"]
    assert "PAYLOAD[1] ;" in got.values


def test_weld_template_with_a_robot(plan: Plan) -> None:
    opts = ExportOptions(weld_template="MySpot {n};")
    (text,) = render_plan(plan, "rapid", opts).values()
    assert rapidchecker.check_format(text) == []
    got = read_rapid_arm(text)
    assert [s for k, s, _ in got.moves if k == "weld"] == ["MySpot 1;", "MySpot 2;", "MySpot 3;"]
    assert "SpotL" not in {k for k, _, _ in got.moves} and not got.values
    files = render_plan(plan, "krl", opts)
    src = next(t for n, t in files.items() if n.endswith(".src"))
    krl = read_krl_arm(src, next(t for n, t in files.items() if n.endswith(".dat")))
    assert [s for k, s, _ in krl.moves if k == "weld"] == ["MySpot 1;", "MySpot 2;", "MySpot 3;"]
    (ls,) = render_plan(plan, "tp", opts).values()
    tp = read_tp_arm(ls)
    assert "SPOT" not in {k for k, _, _ in tp.moves}
    assert len([s for k, s, _ in tp.moves if k == "weld"]) == 3


def test_no_home() -> None:
    p = arm_plan(home=False, robot_home=False)
    for fmt in ("rapid", "krl", "tp"):
        text = "\n".join(render_plan(p, fmt).values())
        assert "No home in the plan" in text.replace("\n  ! ", " ").replace(" ;", "")
        assert "jHome" not in text
    (text,) = render_plan(p, "rapid").values()
    got = read_rapid_arm(text)
    assert got.moves[0][:2] == ("MoveJ", "pA1")
    assert got.moves[-1][:2] == ("MoveL", f"pA{len(p.sequence)}")


def test_home_without_home_legs_is_said() -> None:
    p = arm_plan(home=False)
    (text,) = render_plan(p, "rapid").values()
    got = read_rapid_arm(text)
    assert [k for k, _, _ in got.moves][:2] == ["MoveAbsJ", "MoveJ"]
    assert "the route are not planned" in text


def test_unproven_robot_legs_are_refused(plan: Plan) -> None:
    r = plan.robot
    assert r is not None
    unproven = dataclasses.replace(plan, robot=dataclasses.replace(r, unproven_legs=(1,)))
    legs = list(plan.legs)
    legs[2] = dataclasses.replace(legs[2], axes_path=None)
    missing = dataclasses.replace(plan, legs=tuple(legs))
    for bad in (unproven, missing):
        for fmt in ("rapid", "krl", "tp", "csv"):
            with pytest.raises(PlanVerificationError, match="no proven collision-free"):
                render_plan(bad, fmt)


@pytest.mark.parametrize("tamper", ["start", "retract", "turn"])
def test_a_path_that_does_not_fit_the_welds_is_refused(plan: Plan, tamper: str) -> None:
    legs = list(plan.legs)
    path = np.array(legs[1].axes_path)
    if tamper == "start":
        path[0, 0] += 0.5  # no longer the weld's axes
        match = "does not start at the axes"
    elif tamper == "retract":
        path[1] = (path[0] + path[2]) / 2  # the retract end is not on the approach point
        match = "does not pass through the leg's first stop"
    else:  # the same approach pose one turn of axis 6 away from where the next leg leaves
        path[-2, 5] -= 360.0
        match = "another orientation or configuration"
    legs[1] = dataclasses.replace(legs[1], axes_path=path)
    with pytest.raises(PlanFileError, match=match):
        render_plan(dataclasses.replace(plan, legs=tuple(legs)), "rapid")


def test_frame_with_a_robot_is_refused(plan: Plan) -> None:
    with pytest.raises(ParameterError, match="--frame with a plan made for a robot"):
        render_plan(plan, "rapid", ExportOptions(frame=Frame(1.0, 0, 0, 0, 0, 0)))


@pytest.mark.parametrize("name", ["pW1", "jHome", "jL2_3", "XpA1", "SpotL", "MoveAbsJ", "BAS"])
def test_names_the_programs_use_are_refused(name: str) -> None:
    with pytest.raises(ParameterError, match="reserved word"):
        ExportOptions(name=name)


def test_a_plan_without_a_robot_says_so() -> None:
    p = weldpath.plan(None, _plain_joints(), home=(0, 0, 300))
    for fmt in ("rapid", "krl", "tp"):
        text = "\n".join(render_plan(p, fmt).values())
        assert "The plan has no robot" in text
        assert "MoveAbsJ" not in text and "E6AXIS" not in text and "SPOT : TRUE" not in text


def _plain_joints() -> list[weldpath.inputs.Joint]:
    return [
        weldpath.inputs.Joint(f"j{i}", np.array([100.0 * i, 0, 0]), np.array([0, 0, 1.0]))
        for i in range(3)
    ]


def test_export_cli_with_a_robot(tmp_path: Path) -> None:
    p = arm_plan(left_out=False)
    path = weldpath.write_plan(p, tmp_path / "plan.json")
    r = run_cli("export", path, "--format", "rapid,krl,tp", "--out", tmp_path / "p")
    assert r.returncode == 0, r.stderr
    mod = (tmp_path / "p" / "weldpath.mod").read_text()
    assert rapidchecker.check_format(mod) == []
    read_rapid_arm(mod)
    read_tp_arm((tmp_path / "p" / "WELDPATH.ls").read_text())
    r = run_cli("export", path, "--frame", "1,2,3,0,0,0", "--out", tmp_path / "q")
    assert r.returncode == 2 and "--frame with a plan made for a robot" in r.stderr, r.stderr
    assert not (tmp_path / "q").exists()


READERS = {"rapid": read_rapid_files, "krl": read_krl_files, "tp": read_tp_files}


@pytest.mark.parametrize("fmt", ["rapid", "krl", "tp"])
def test_long_programs_are_split(plan: Plan, fmt: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """With the limit at 8 steps the program becomes a main program calling parts, cut after
    a retract; read together they are the whole program, move for move."""
    from weldpath.outputs.export import krl, rapid, tp

    whole = READERS[fmt](render_plan(plan, fmt))
    assert not any(k == "call" for k, _, _ in whole.moves)
    monkeypatch.setattr({"rapid": rapid, "krl": krl, "tp": tp}[fmt], "MAX_STEPS", 8)
    files = render_plan(plan, fmt)
    per_program = 2 if fmt == "krl" else 1
    assert len(files) == per_program * (1 + len(plan.legs)), sorted(files)
    split = READERS[fmt](files)
    assert split.moves == whole.moves
    assert split.targets.keys() == whole.targets.keys()
    assert split.joints.keys() == whole.joints.keys()
    for name, axes in whole.joints.items():
        np.testing.assert_allclose(split.joints[name], axes)
    np.testing.assert_allclose(split.tool[0], whole.tool[0])
    if fmt == "rapid":
        for text in files.values():
            assert rapidchecker.check_format(text) == [], text


def test_export_cli_refuses_unproven_robot_legs(tmp_path: Path) -> None:
    p = arm_plan(left_out=False)
    legs = list(p.legs)
    legs[1] = dataclasses.replace(legs[1], axes_path=None, motion_s=None)
    r = p.robot
    assert r is not None
    bad = dataclasses.replace(p, legs=tuple(legs), robot=dataclasses.replace(r, unproven_legs=(1,)))
    path = weldpath.write_plan(bad, tmp_path / "plan.json")
    result = run_cli("export", path, "--out", tmp_path / "p")
    assert result.returncode == 1, result.stderr
    assert "no proven collision-free joint path" in result.stderr
    assert not (tmp_path / "p").exists()


def test_csv_with_a_robot(plan: Plan, model: RobotModel) -> None:
    """The weld table in the robot base (robot.base's inverse), with the axes: FK of the axes
    with the tool is the row's pose."""
    (text,) = render_plan(plan, "csv").values()
    rows = read_csv(text, arm=True)
    assert [r["id"] for r in rows] == list(plan.sequence)
    for row in rows:
        axes = np.array([float(row[f"j{i}"]) for i in range(1, 7)])
        pose = plan.pose(row["id"])
        assert pose.axes is not None
        np.testing.assert_allclose(axes, pose.axes, atol=1e-6)
        t = model.fk(np.radians(axes)) @ frame(TOOL)
        q = np.array([float(row[k]) for k in ("qw", "qx", "qy", "qz")])
        np.testing.assert_allclose(t[:3, 3], [float(row[k]) for k in "xyz"], atol=1e-3)
        np.testing.assert_allclose(t[:3, :3], quaternion_to_matrix(q), atol=1e-6)


def test_a_blend_never_reaches_the_arms_joint_targets(
    plan: Plan, caplog: pytest.LogCaptureFixture
) -> None:
    """``blend > 0`` in the plan's robot parameters: the programs of a plan with a robot still
    stop exactly at every target (a blend would leave the checked joint path), say so in the
    header, and the library warns; the same plan without its robot blends as asked."""
    config = dict(plan.parameters.get("config") or {})
    config["robot"] = {**dict(config.get("robot") or {}), "blend": 25.0}
    blended = dataclasses.replace(plan, parameters={**plan.parameters, "config": config})
    with caplog.at_level("WARNING", logger="weldpath.outputs.export.program"):
        files = {
            fmt: "\n".join(render_plan(blended, fmt).values()) for fmt in ("rapid", "krl", "tp")
        }
    assert "blend 25 mm is not used" in caplog.text
    rapid, krl, tp = files["rapid"], files["krl"], files["tp"]
    assert "zWeldpath" not in rapid and "MoveAbsJ jL" in rapid
    assert all(",fine," in ln for ln in rapid.splitlines() if ln.strip().startswith("Move"))
    moves = [ln.split(";")[0] for ln in krl.splitlines() if ln.strip().startswith(("PTP", "LIN"))]
    assert moves and not [m for m in moves if "C_PTP" in m or "C_DIS" in m]
    assert "$APO.CPTP = 1" in krl
    moves = [ln for ln in tp.splitlines() if re.search(r":\s*[JL] P\[", ln)]
    assert moves and all(" FINE" in ln and "CNT" not in ln for ln in moves)
    assert "Every target is an exact stop" in rapid.replace("\n  ! ", " ")
    # without the robot, the same recorded blend gives zones (the TCP's programs blend)
    plain = dataclasses.replace(
        blended,
        robot=None,
        poses=tuple(dataclasses.replace(p, axes=None, configuration=None) for p in blended.poses),
        legs=tuple(dataclasses.replace(leg, axes_path=None, motion_s=None) for leg in blended.legs),
    )
    (text,) = render_plan(plain, "rapid").values()
    assert "zWeldpath" in text
