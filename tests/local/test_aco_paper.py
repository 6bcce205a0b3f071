"""ACO and SO-ACO on the paper scene, joints 3 -> 7 (paper section 4.2-4.3, Figures 6 and 9)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from weldpath.environment import Environment, build_environment
from weldpath.inputs import load_workpiece, read_joints
from weldpath.local import plan_path
from weldpath.local.aco import AcoParams


@pytest.fixture(scope="module")
def paper_env() -> Environment:
    from weldpath.scenes import get_scene  # core: a missing scene must fail, not skip

    scene = get_scene("paper")
    return build_environment(load_workpiece(list(scene.meshes)), read_joints(scene.joints))


def test_aco_3_to_7_near_the_six_connected_optimum(paper_env: Environment) -> None:
    a, b = paper_env.virtual_of("3").position, paper_env.virtual_of("7").position
    opt = plan_path(paper_env, a, b, "astar6").length
    r = plan_path(paper_env, a, b, "aco", AcoParams(), np.random.default_rng(0))
    assert r.found
    # the paper finds 330 mm, its 6-connected optimum; N = M = 50 gets within 10 % of ours
    assert opt - 1e-9 <= r.length <= 1.10 * opt
    assert len(r.history["best"]) == 50


def test_so_aco_3_to_7_matches_the_default_planner(paper_env: Environment) -> None:
    a, b = paper_env.virtual_of("3").position, paper_env.virtual_of("7").position
    default = plan_path(paper_env, a, b)
    so = plan_path(paper_env, a, b, "so-aco", AcoParams(), np.random.default_rng(0))
    assert so.found and default.found
    assert so.length <= 1.02 * default.length
    assert so.length < so.stats["aco_length"]
    assert paper_env.checker.polyline_clearance(so.waypoints) >= paper_env.clearance - 1e-6
    assert so.length >= np.linalg.norm(b - a) - 1e-9


def test_cli_table3_defaults_to_the_paper_scene(paper_env: Environment, tmp_path: Path) -> None:
    from tests.cli.helpers import run_cli_subprocess

    # the end-to-end `weldpath experiment` process (test_table3.py runs it in-process)
    proc = run_cli_subprocess(
        "experiment", "table3", "--sizes", "4", "--runs", "2", "--out", tmp_path, "--json"
    )
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert [r["method"] for r in rows] == ["ACO", "SO-ACO"]
    assert rows[0]["found"] == rows[1]["found"] == 2
    assert rows[1]["length_mean"] < rows[0]["length_mean"]
