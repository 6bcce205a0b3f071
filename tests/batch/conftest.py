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


#: The joints of the paper scene the jobs keep (3 -> 7 among them): 15 legs instead of 105.
KEEP = ("1", "3", "5", "7", "9", "11")


@pytest.fixture
def jobs_file(tmp_path: Path) -> Path:
    """``jobs.toml`` with three jobs (paper part with six of its joints, the same joints as
    points only, a missing joint file)."""
    scene = get_scene("paper")
    folder = tmp_path / "paper"
    folder.mkdir()
    for f in scene.meshes:
        shutil.copy(f, folder / Path(f).name)
    rows = scene.joints.read_text(encoding="utf-8").splitlines()
    keep = [r for r in rows[1:] if r.split(",")[0] in KEEP]
    assert len(keep) == len(KEEP)
    (folder / "joints.csv").write_text("\n".join([rows[0], *keep]) + "\n", encoding="utf-8")
    path = tmp_path / "jobs.toml"
    path.write_text(JOBS, encoding="utf-8")
    return path
