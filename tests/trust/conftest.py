"""Fixtures of the trust tests: a planned clamp scene, tampered copies of its plan, and the
CLI run in this process."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from tests.cli.helpers import run_cli
from tests.pipeline.scenes import ClampScene, write_clamp_scene

from weldpath.cli.main import main

Cli = Callable[..., tuple[int, str, str]]


@pytest.fixture
def cli() -> Cli:
    """Run ``weldpath ARGS`` in this process (:func:`tests.cli.helpers.run_cli`): (exit code,
    stdout, stderr); the log lines are in stderr as a user sees them, and in ``caplog``."""

    def run(*args: object) -> tuple[int, str, str]:
        r = run_cli(*map(str, args))
        assert "Traceback" not in r.stderr
        return r.returncode, r.stdout, r.stderr

    return run


@pytest.fixture(scope="session")
def scene_dir(tmp_path_factory: pytest.TempPathFactory) -> ClampScene:
    return write_clamp_scene(tmp_path_factory.mktemp("trust-scene"))


@pytest.fixture(scope="session")
def plan_path(scene_dir: ClampScene, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A good plan of the clamp scene (plate top at z = 2, clamp wall at x = 0)."""
    out = scene_dir.folder / "plan"
    code = main(
        [
            "plan",
            "--mesh",
            str(scene_dir.meshes[0]),
            "--mesh",
            str(scene_dir.meshes[1]),
            "--joints",
            str(scene_dir.joints_file),
            "--out",
            str(out),
            "--no-figures",
            "--no-cache",
            "--no-progress",
            "--workers",
            "1",
        ]
    )
    assert code == 0
    return out / "plan.json"


@pytest.fixture
def tamper(plan_path: Path, tmp_path: Path) -> Callable[[Callable[[dict], None]], Path]:
    """A copy of the good plan, edited, beside it (so its relative mesh paths still work)."""
    count = [0]

    def make(edit: Callable[[dict], None]) -> Path:
        data = json.loads(plan_path.read_text())
        edit(data)
        count[0] += 1
        out = plan_path.with_name(f"tampered-{tmp_path.name}-{count[0]}.json")
        out.write_text(json.dumps(data))
        return out

    return make


def relength(data: dict) -> None:
    """Make every stated length (and the total, bound and gap) true again, so that only the
    intended check can fail."""
    for leg in data["legs"]:
        wp = np.array(leg["waypoints"])
        leg["length"] = float(np.linalg.norm(np.diff(wp, axis=0), axis=1).sum())
        leg["min_clearance"] = None
    data["total_length"] = sum(leg["length"] for leg in data["legs"])
    data["lower_bound"] = min(data["lower_bound"], data["total_length"])
    data["gap"] = (data["total_length"] - data["lower_bound"]) / data["lower_bound"]
    data["optimal"] = data["gap"] == 0.0


def copy_scene(scene: ClampScene, dest: Path) -> ClampScene:
    shutil.copytree(scene.folder, dest, ignore=shutil.ignore_patterns("plan", "tampered-*"))
    return ClampScene(
        dest,
        (dest / "plate.stl", dest / "clamp.stl"),
        dest / "joints.csv",
        scene.workpiece,
        scene.joints,
    )


def plan_args(scene: ClampScene, out: Path, *extra: object) -> list[object]:
    """``weldpath plan`` on ``scene`` into ``out``, quick and quiet (one worker, no figures),
    with ``extra`` flags after."""
    return [
        "plan",
        "--mesh",
        scene.meshes[0],
        "--mesh",
        scene.meshes[1],
        "--joints",
        scene.joints_file,
        "--out",
        out,
        "--no-figures",
        "--no-progress",
        "--workers",
        "1",
        *extra,
    ]
