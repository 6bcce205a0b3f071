"""``weldpath plan --approach D --objective time`` and ``weldpath check`` on the result."""

from __future__ import annotations

import json
from pathlib import Path

from tests.cli.helpers import run_cli
from tests.pipeline.scenes import write_clamp_scene


def test_approach_and_time_objective_from_the_command_line(tmp_path: Path) -> None:
    scene = write_clamp_scene(tmp_path / "scene")
    out = tmp_path / "out"
    meshes = [a for m in scene.meshes for a in ("--mesh", m)]
    r = run_cli(
        "plan",
        *meshes,
        "--joints",
        scene.joints_file,
        "--out",
        out,
        "--workers",
        "1",
        "--no-cache",
        "--approach",
        "25",
        "--objective",
        "time",
        "--json",
    )
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["objective"]["name"] == "time" and summary["objective"]["unit"] == "s"
    data = json.loads((out / "plan.json").read_text())
    assert data["parameters"]["approach"] == 25.0
    assert data["parameters"]["config"]["plan"]["objective"] == "time"
    assert all(len(j["approach"]) == 3 for j in data["joints"])
    html = (out / "plan.html").read_text()
    assert "approach and retract" in html and "leg motion time" in html
    r = run_cli("check", out / "plan.json", "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    assert json.loads(r.stdout)["checked"]["approaches"] == len(data["joints"])
    # the recorded parameters repeat the run
    r = run_cli(
        "plan",
        "--config",
        out / "plan.json",
        *meshes,
        "--joints",
        scene.joints_file,
        "--out",
        tmp_path / "again",
        "--workers",
        "1",
        "--no-cache",
        "--json",
    )
    assert r.returncode == 0, r.stderr
    again = json.loads((tmp_path / "again" / "plan.json").read_text())
    assert again["sequence"] == data["sequence"] and again["joints"] == data["joints"]
    r = run_cli(
        "plan",
        *meshes,
        "--joints",
        scene.joints_file,
        "--out",
        tmp_path / "bad",
        "--approach",
        "3",
        "--no-cache",
    )
    assert r.returncode == 2 and "approach 3 mm must exceed" in r.stderr
