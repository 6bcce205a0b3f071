"""``weldpath check`` misses nothing: every tampering of the probe fails (exit 1), bad numbers
never crash natively (exit 2), and the closest approach is the true one."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from tests.trust.conftest import Cli, relength


def test_good_plan_passes_with_true_closest_approach(cli: Cli, plan_path: Path) -> None:
    code, out, _ = cli("check", plan_path, "--json")
    report = json.loads(out)
    assert code == 0 and report["ok"], report["failures"]
    assert report["checked"]["min_distance"] >= 5.0 - 1e-6


@pytest.mark.parametrize("delta", [1e-3, 1.0, 2.5])
def test_interior_waypoint_inside_the_clearance_fails(cli: Cli, tamper, delta: float) -> None:
    """An interior waypoint delta mm above the plate (clearance 5) is caught, lengths true."""

    def edit(d: dict) -> None:
        wp = d["legs"][0]["waypoints"]
        mid = (np.array(wp[0]) + np.array(wp[-1])) / 2
        wp.insert(1, [float(mid[0]), float(mid[1]), 2.0 + delta])
        relength(d)

    code, out, _ = cli("check", tamper(edit), "--json")
    report = json.loads(out)
    assert code == 1
    assert any(f["check"] == "clearance" and f["leg"] == 0 for f in report["failures"])
    assert report["checked"]["min_distance"] == pytest.approx(delta, abs=1e-6)


def test_other_mesh_fails(cli: Cli, tamper, tmp_path: Path, plan_path: Path) -> None:
    def edit(d: dict) -> None:
        d["workpiece"]["meshes"][0]["sha256"] = "0" * 64

    code, out, _ = cli("check", tamper(edit))
    assert code == 1 and "FAIL workpiece: mesh" in out


def test_mesh_dropped_from_the_list_fails(cli: Cli, tamper) -> None:
    def edit(d: dict) -> None:
        d["workpiece"]["meshes"] = d["workpiece"]["meshes"][:1]  # the clamp is gone

    code, out, _ = cli("check", tamper(edit))
    assert code == 1 and "workpiece.sha256" in out


@pytest.mark.parametrize("value", [0, -100, "remove", "NaN", "Infinity"])
def test_clearance_must_be_finite_and_positive(
    cli: Cli, tamper, plan_path: Path, value: object
) -> None:
    def edit(d: dict) -> None:
        if value == "remove":
            del d["parameters"]["clearance"]
        elif isinstance(value, str):
            d["parameters"]["clearance"] = value  # replaced by the bare token below
        else:
            d["parameters"]["clearance"] = value

    path = tamper(edit)
    if value in ("NaN", "Infinity"):  # JSON's non-standard tokens, as Python writes them
        path.write_text(
            path.read_text().replace(f'"clearance": "{value}"', f'"clearance": {value}')
        )
        code, _, err = cli("check", path)
        assert code == 2 and "not allowed" in err
        return
    code, out, _ = cli("check", path)
    assert code == 1 and "parameters.clearance" in out


def test_config_clearance_must_agree(cli: Cli, tamper) -> None:
    def edit(d: dict) -> None:
        d["parameters"]["clearance"] = 0.5

    code, out, _ = cli("check", tamper(edit))
    assert code == 1 and "config.grid.clearance" in out


@pytest.mark.parametrize(
    "edit",
    [
        lambda d: d.update(lower_bound=d["total_length"] * 1.5),
        lambda d: d.update(gap=-0.25),
        lambda d: d.update(lower_bound=d["total_length"] * 0.5, gap=1.0, optimal=True),
    ],
    ids=["bound-above-total", "negative-gap", "false-optimal"],
)
def test_bound_gap_and_optimal_must_agree(cli: Cli, tamper, edit) -> None:
    code, out, _ = cli("check", tamper(edit))
    assert code == 1 and "FAIL bound" in out


def test_route_and_virtual_joints_moved_10m_fail(cli: Cli, tamper) -> None:
    shift = np.array([10_000.0, 0.0, 0.0])

    def edit(d: dict) -> None:
        for j in d["joints"]:
            j["virtual"] = (np.array(j["virtual"]) + shift).tolist()
        for leg in d["legs"]:
            leg["waypoints"] = (np.array(leg["waypoints"]) + shift).tolist()

    code, out, _ = cli("check", tamper(edit), "--json")
    report = json.loads(out)
    assert code == 1 and {f["check"] for f in report["failures"]} >= {"virtual"}
    assert report["checked"]["min_distance"] > 9_000  # the true distance, not a cap


def test_one_virtual_joint_200mm_away_fails(cli: Cli, tamper) -> None:
    def edit(d: dict) -> None:
        j = d["joints"][0]
        new = (np.array(j["virtual"]) + np.array([0.0, 0.0, 200.0])).tolist()
        for leg in d["legs"]:
            if leg["from"] == j["id"]:
                leg["waypoints"][0] = new
            if leg["to"] == j["id"]:
                leg["waypoints"][-1] = new
        j["virtual"] = new
        relength(d)

    code, out, _ = cli("check", tamper(edit))
    assert code == 1 and "FAIL virtual: joint" in out and "max_snap" in out


def test_joint_removed_everywhere_fails(cli: Cli, tamper) -> None:
    """Drop the last joint of the sequence from joints, sequence and legs together."""

    def edit(d: dict) -> None:
        last = d["sequence"][-1]
        d["joints"] = [j for j in d["joints"] if j["id"] != last]
        d["sequence"] = d["sequence"][:-1]
        d["legs"] = d["legs"][:-1]
        for key in ("poses",):
            d.pop(key, None)
        relength(d)

    code, out, _ = cli("check", tamper(edit))
    assert code == 1 and "joints_sha256" in out


def test_joint_file_given_must_match(cli: Cli, plan_path: Path, tmp_path: Path) -> None:
    other = tmp_path / "joints.csv"
    other.write_text("id,x,y,z,nx,ny,nz\n1,-30,0,2,0,0,1\n2,30,0,2,0,0,1\n")
    code, out, _ = cli("check", plan_path, "--joints", other)
    assert code == 1 and "other joints" in out


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e300", "0", "-1"])
def test_check_clearance_flag_is_validated(cli: Cli, plan_path: Path, value: str) -> None:
    code, _, err = cli("check", plan_path, f"--clearance={value}")
    assert code == 2 and "--clearance" in err


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity"])
def test_non_finite_anywhere_in_the_plan_is_refused(cli: Cli, tamper, token: str) -> None:
    def edit(d: dict) -> None:
        d["parameters"]["config"]["grid"]["cell"] = "TOKEN"

    path = tamper(edit)
    path.write_text(path.read_text().replace('"TOKEN"', token))
    code, _, err = cli("check", path)
    assert code == 2 and "not allowed" in err


def test_huge_numbers_in_the_plan_do_not_crash(cli: Cli, tamper) -> None:
    def edit(d: dict) -> None:
        d["parameters"]["clearance"] = 1e300
        d["parameters"]["cell"] = 1e300
        d["parameters"]["config"]["grid"]["max_snap"] = 100_000

    code, out, _ = cli("check", tamper(edit))
    assert code == 1 and "parameters" in out
