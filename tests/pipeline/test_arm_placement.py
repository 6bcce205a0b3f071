"""A plan whose robot is placed by the search (``--robot-base auto``) and starts from its home.

The scene of tests/pipeline/test_arm_plan.py: at the fixed base there the KR 210 reaches four
of the five welds; placed by the search it reaches all five.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from tests.cli.helpers import CliResult, run_cli
from tests.pipeline.scenes import quick_legs
from tests.pipeline.test_arm_plan import BASE, scene  # noqa: F401 (the module's fixture)

import weldpath
from weldpath.check import check_plan
from weldpath.check.arm import frame_matrix
from weldpath.errors import WeldpathError
from weldpath.inputs import load_workpiece
from weldpath.inputs.robot import load_robot
from weldpath.model.plan import Plan
from weldpath.model.statistics import PlacementStats
from weldpath.pipeline import plan as plan_job
from weldpath.pipeline.arm import ArmParams, parse_base
from weldpath.pipeline.config import PlanParams
from weldpath.robot.candidates import torch_candidates
from weldpath.robot.kinematics import ArmKinematics
from weldpath.robot.reach import Placement, reach_at_welds


def _auto_args(folder: Path) -> list[str]:
    """``weldpath plan`` of the scene in ``folder`` with the KR 210 placed by the search."""
    args = ["plan", "--mesh", str(folder / "flange.stl"), "--joints", str(folder / "joints.csv")]
    return [*args, "--robot", "kr210", "--robot-base", "auto", "--no-cache", "--no-figures"]


@pytest.fixture(scope="module")
def placed_cli(scene: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[CliResult, Path]:  # noqa: F811
    """``weldpath plan --robot kr210 --robot-base auto`` on the scene, once: (the run, its
    plan file). The placed plan the tests read is the one it wrote (the same parameters
    planned again in this process give the same plan, at 2 s more)."""
    out = tmp_path_factory.mktemp("placed") / "out"
    return run_cli(*_auto_args(scene), "--out", out, "--no-progress"), out / "plan.json"


@pytest.fixture(scope="module")
def placed(placed_cli: tuple[CliResult, Path]) -> Plan:
    res, path = placed_cli
    assert res.returncode == 0, res.stderr
    return weldpath.load_plan(path)


def test_the_placed_robot_reaches_every_weld(placed: Plan) -> None:
    p = placed
    assert sorted(p.sequence) == ["w0", "w1", "w2", "w3", "w4"] and not p.unreachable
    report = check_plan(p)
    assert report.ok, report.failures
    assert report.checked["robot_home"] == 1
    assert p.statistics.arm is not None
    found = p.statistics.arm.placement
    assert found is not None and found.served == found.welds == 5
    # ranked by collision-free reach (the part's mesh is given): every weld clear there
    assert found.clear == 5 and found.clear_searched >= 1
    assert PlacementStats.from_dict(found.to_dict()) == found
    x, y, z, rz = found.base
    assert p.robot is not None
    assert np.allclose(p.robot.base[:3], (x, y, z))
    assert math.degrees(2 * math.atan2(p.robot.base[6], p.robot.base[3])) == pytest.approx(rz)
    assert z == pytest.approx(-50.0)  # the part's floor level (the box section's bottom)
    # the fixed base of test_arm_plan reaches four: the search is better, by the same rule
    kin = ArmKinematics(load_robot("kr210"))
    tool = frame_matrix(p.robot.tool)
    cands = [
        torch_candidates(np.array([0.0, yy, 0.0]), np.array([0, 0, 1.0]), 36)
        for yy in (-90.0, -45.0, 0.0, 45.0, 90.0)
    ]
    here = reach_at_welds(kin, Placement(frame_matrix(p.robot.base), tool), cands)
    assert sum(r.reason is None for r in here) == 5
    base = np.eye(4)
    base[:3, 3] = BASE[:3]
    there = reach_at_welds(kin, Placement(base, tool), cands)
    assert sum(r.reason is None for r in there) == 4


def test_the_home_is_recorded_and_checked(placed: Plan) -> None:
    p = placed
    assert p.robot is not None and p.robot.home is not None
    assert np.allclose(p.robot.home, [0, -90, 90, 0, 0, 0])
    bad = dataclasses.replace(
        p, robot=dataclasses.replace(p.robot, home=np.array([0, -150, 90, 0, 0, 0.0]))
    )
    msgs = [f.message for f in check_plan(bad).failures if f.check == "robot"]
    assert any("robot.home is outside the joint limits: joint_2 -150" in m for m in msgs)


def test_a_home_override(scene: Path) -> None:  # noqa: F811
    arm = ArmParams("kr210", base=BASE, home=(10, -80, 80, 0, 45, 0))
    params = PlanParams(legs=quick_legs(), arm=arm, skip_unreachable=True)
    work = load_workpiece([scene / "flange.stl"])
    joints = weldpath.read_joints(scene / "joints.csv")
    p = plan_job(work, joints, params)
    assert p.robot is not None and p.robot.home is not None
    assert np.allclose(p.robot.home, [10, -80, 80, 0, 45, 0])
    bad = dataclasses.replace(arm, home=(0, 0, 0, 0, 0, 0))  # the KR 210's axis 2 stops at -5
    with pytest.raises(WeldpathError, match="outside the joint limits"):
        plan_job(work, joints, dataclasses.replace(params, arm=bad))


def test_auto_and_home_round_trip_through_toml(tmp_path: Path) -> None:
    p = PlanParams.from_options(
        arm="kr210",
        arm_params={"base": "auto", "home": (0, -90, 90, 0, 30, 0), "base_z": -10, "base_clear": 3},
    )
    assert p.arm.base == "auto" and p.arm.home == (0, -90, 90, 0, 30, 0)
    assert p.arm.placement.clear_top == 3
    path = tmp_path / "p.toml"
    path.write_text(p.to_toml())
    q = PlanParams.from_toml(path)
    assert q.arm == p.arm
    assert parse_base("auto") == "auto" and parse_base("1,2,3,4") == (1.0, 2.0, 3.0, 4.0)
    with pytest.raises(WeldpathError, match="base"):
        ArmParams("kr210", base="somewhere")  # type: ignore[arg-type]
    with pytest.raises(WeldpathError, match="home"):
        ArmParams("kr210", home=(0.0, 1.0))


def test_plan_cli_robot_base_auto(
    scene: Path,  # noqa: F811
    tmp_path: Path,
    placed_cli: tuple[CliResult, Path],
) -> None:
    args = _auto_args(scene)
    res = placed_cli[0]
    assert res.returncode == 0, res.stderr
    line = next(s for s in res.stdout.splitlines() if s.startswith("robot "))
    assert "kr210 at base" in line and "reaches 5 of 5 welds, 5 collision-free" in line
    res = run_cli(*args, "--out", tmp_path / "o2", "--no-progress", "--json")
    assert res.returncode == 0, res.stderr
    robot = json.loads(res.stdout)["robot"]
    assert robot["name"] == "kr210" and robot["placement"]["served"] == 5
    assert robot["placement"]["clear"] == 5
    assert robot["home"] == [0, -90, 90, 0, 0, 0]
    data = json.loads((tmp_path / "o2" / "plan.json").read_text())
    assert data["robot"]["base"][:3] == robot["base"][:3]


def test_the_demo_places_the_robot_unless_a_base_is_given(tmp_path: Path) -> None:
    import argparse

    from weldpath.cli.cmd_demo import _base_given

    def ns(**kw: object) -> argparse.Namespace:
        return argparse.Namespace(**{"robot_base": None, "settings": [], "config": None, **kw})

    assert not _base_given(ns())
    assert _base_given(ns(robot_base="0,0,0,0"))
    assert _base_given(ns(settings=["arm.base=[1, 2, 3, 4]"]))
    cfg = tmp_path / "c.toml"
    cfg.write_text('[arm]\nname = "kr210"\n')
    assert not _base_given(ns(config=cfg))
    cfg.write_text('[arm]\nname = "kr210"\nbase = [0, -2000, 0, 90]\n')
    assert _base_given(ns(config=cfg))


def test_demo_with_a_robot_places_it(tmp_path: Path) -> None:
    res = run_cli(
        "demo", "--robot", "kr210", "--no-figures", "--out", tmp_path / "d", "--no-progress"
    )
    assert res.returncode == 0, res.stderr
    line = next(s for s in res.stdout.splitlines() if s.startswith("robot "))
    assert "placed: reaches 15 of 15 welds" in line, line
    data = json.loads((tmp_path / "d" / "plan.json").read_text())
    assert data["parameters"]["config"]["arm"]["base"] == "auto"
    assert data["statistics"]["arm"]["placement"]["served"] == 15


def test_a_gun_on_the_placed_arm(scene: Path) -> None:  # noqa: F811
    """With the C-gun the search counts the gun's chosen poses and free turns: the placed arm
    serves every weld the gun fits, the plan checks, and the report draws the gun."""
    pytest.importorskip("coal")
    from weldpath.outputs.robot_view import robot_animation
    from weldpath.pipeline.gun import GunParams

    params = PlanParams(
        legs=quick_legs(), gun=GunParams("c-gun"), arm=ArmParams("kr210", base="auto")
    )
    work = load_workpiece([scene / "flange.stl"])
    p = plan_job(work, weldpath.read_joints(scene / "joints.csv"), params)
    assert sorted(p.sequence) == ["w0", "w1", "w2", "w3", "w4"] and not p.unreachable
    assert p.statistics.arm is not None
    found = p.statistics.arm.placement
    assert found is not None and found.served == found.welds == 5
    report = check_plan(p)
    assert report.ok, report.failures
    anim = robot_animation(p)
    assert anim is not None and anim.parts[-1] == "tool"
    assert p.gun is not None and p.robot is not None
    # the gun's TCP (its mesh frame's origin through the TCP) sits on each weld
    for k, label in enumerate(anim.labels):
        if label in p.sequence:
            pose = next(q for q in p.poses if q.id == label)
            np.testing.assert_allclose(anim.frames[k, -1][:3, 3], pose.position, atol=1e-6)
