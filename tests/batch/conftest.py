"""A jobs file over copies of the built-in scenes."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from weldpath.scenes import get_scene

JOBS = """\
[defaults.params]
legs = { mode = "all" }

[[job]]
name = "paper"
meshes = ["paper/part.stl"]
joints = "paper/joints.csv"

[[job]]
name = "points"
joints = "paper/joints.csv"
[job.params]
plan = { seed = 2, closed = true }

[[job]]
name = "broken"
meshes = ["paper/part.stl"]
joints = "paper/missing.csv"
"""


@pytest.fixture
def jobs_file(tmp_path: Path) -> Path:
    """``jobs.toml`` with three jobs (paper scene, points only, a missing joint file)."""
    scene = get_scene("paper")
    folder = tmp_path / "paper"
    folder.mkdir()
    for f in (*scene.meshes, scene.joints):
        shutil.copy(f, folder / Path(f).name)
    path = tmp_path / "jobs.toml"
    path.write_text(JOBS, encoding="utf-8")
    return path
