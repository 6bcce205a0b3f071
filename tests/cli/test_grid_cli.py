"""``weldpath grid`` and input errors through the CLI: exit 2, a clear message, no traceback
(in this process; tests/cli/test_helpers.py runs ``grid`` as a real process)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import trimesh
from tests.cli.helpers import CliResult, run_cli


@pytest.fixture
def job(tmp_path: Path) -> tuple[Path, Path]:
    mesh = tmp_path / "plate.stl"
    trimesh.creation.box(extents=(100, 100, 4)).export(mesh)
    joints = tmp_path / "joints.csv"
    joints.write_text("id,x,y,z,nx,ny,nz\nA,-30,0,2,0,0,1\nB,30,0,2,0,0,1\n")
    return mesh, joints


def test_grid_json(job: tuple[Path, Path]) -> None:
    mesh, joints = job
    # in this process: `weldpath grid` runs end to end as a real process in
    # tests/cli/test_helpers.py (its output compared with this runner's, line for line)
    r = run_cli("grid", "--mesh", mesh, "--joints", joints, "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    for key in (
        "cell",
        "clearance",
        "rule",
        "shape",
        "origin",
        "obstacle_cells",
        "free_cells",
        "time_s",
        "virtual_joints",
    ):
        assert key in info
    assert info["cell"] == 5.0 and info["rule"] == "distance"
    assert info["obstacle_cells"] + info["free_cells"] == info["cells"]
    assert set(info["virtual_joints"]) == {"A", "B"}
    assert info["virtual_joints"]["A"][2] > 2.0  # above the plate, on the normal side


def test_grid_options_and_png(job: tuple[Path, Path], tmp_path: Path) -> None:
    mesh, joints = job
    png = tmp_path / "grid.png"
    r = run_cli(
        "grid",
        "--mesh",
        mesh,
        "--joints",
        joints,
        "--cell",
        "4",
        "--clearance",
        "3",
        "--rule",
        "paper",
        "--bounds=-60,-60,-20,60,60,20",
        "--png",
        png,
        "--json",
    )
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["cell"] == 4.0 and info["clearance"] == 3.0 and info["rule"] == "paper"
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    r = run_cli("grid", "--mesh", mesh, "--joints", joints)
    assert r.returncode == 0 and "obstacle" in r.stdout and "cells" in r.stdout


def _expect_input_error(r: CliResult, *fragments: str) -> None:
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    for f in fragments:
        assert f in r.stderr, r.stderr


@pytest.mark.parametrize(
    ("rows", "fragments"),
    [
        ("id,x,y,z\nA,0,0,2\nB,0,oops,2\n", ("joints.csv:3:", "not a number")),
        ("id,x,y,z\nA,0,0,2\nA,1,0,2\n", ("joints.csv:3:", "duplicate joint id 'A'")),
        ("id,x,y,z\nA,0,0,2\nB,nan,0,2\n", ("joints.csv:3:", "not finite")),
        ("id,x,y,z\nA,0,0,2\nB,inf,0,2\n", ("joints.csv:3:", "not finite")),
        ("id,x,y,z\nA,0,0,2\n", ("at least 2 joints",)),
        ("id,x,y,z\nA,0,0,2\nB,1,2\n", ("joints.csv:3:", "expected 4 fields")),
    ],
)
def test_bad_joint_files(job: tuple[Path, Path], rows: str, fragments: tuple[str, ...]) -> None:
    mesh, joints = job
    joints.write_text(rows)
    _expect_input_error(run_cli("grid", "--mesh", mesh, "--joints", joints), *fragments)


def test_bad_meshes(job: tuple[Path, Path], tmp_path: Path) -> None:
    _, joints = job
    empty = tmp_path / "empty.stl"
    empty.write_bytes(b"")
    _expect_input_error(run_cli("grid", "--mesh", empty, "--joints", joints), "empty.stl")
    _expect_input_error(
        run_cli("grid", "--mesh", tmp_path / "nope.stl", "--joints", joints),
        "nope.stl",
        "not found",
    )
    bad = tmp_path / "bad.ply"
    bad.write_text("ply\nformat nonsense\n")
    _expect_input_error(run_cli("grid", "--mesh", bad, "--joints", joints), "bad.ply")


def test_joint_that_cannot_be_snapped_is_named(job: tuple[Path, Path]) -> None:
    mesh, joints = job
    joints.write_text("id,x,y,z,nx,ny,nz\nA,-30,0,2,0,0,1\nW7,0,0,0,1,0,0\n")  # along plate
    _expect_input_error(
        run_cli("grid", "--mesh", mesh, "--joints", joints, "--max-snap", "2"), "joint W7"
    )


def test_warnings_far_joint_and_metres(job: tuple[Path, Path], tmp_path: Path) -> None:
    mesh, joints = job
    joints.write_text("id,x,y,z\nA,-30,0,2\nFAR,0,0,30\n")
    r = run_cli("grid", "--mesh", mesh, "--joints", joints)
    assert r.returncode == 0 and "FAR" in r.stderr and "warning" in r.stderr.lower()
    small = tmp_path / "metres.stl"
    trimesh.creation.box(extents=(1.0, 1.0, 0.004)).export(small)
    joints.write_text("id,x,y,z\nA,0,0,0.002\nB,0.1,0,0.002\n")
    r = run_cli("grid", "--mesh", small, "--joints", joints)
    assert "metres" in r.stderr


def test_bad_parameters_exit_2(job: tuple[Path, Path]) -> None:
    mesh, joints = job
    _expect_input_error(run_cli("grid", "--mesh", mesh, "--joints", joints, "--cell", "-1"), "cell")
    _expect_input_error(
        run_cli("grid", "--mesh", mesh, "--joints", joints, "--bounds", "1,2,3"), "bounds"
    )
    _expect_input_error(
        run_cli(
            "grid", "--mesh", mesh, "--joints", joints, "--cell", "0.05", "--max-memory", "0.01"
        ),
        "GiB",
    )
    _expect_input_error(run_cli("grid", "--joints", joints), "--mesh")
