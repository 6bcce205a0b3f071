"""``weldpath plan --executor dask``: the same plan file as the process pool, and a clear
message (exit 2) without the ``dask`` extra."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.cli.helpers import run_cli
from tests.distributed.conftest import strip_timings
from weldpath.cli.main import main
from weldpath.distributed import require_distributed
from weldpath.errors import MissingDependencyError
from weldpath.scenes import get_scene

COMMON = (
    "--demo",
    "paper",
    "--no-figures",
    "--no-cache",
    "--no-progress",
    "--set",
    "legs.mode=all",
)


def test_plan_on_a_dask_scheduler_matches_the_pool(dask_client: Any, tmp_path: Path) -> None:
    """``--executor dask --scheduler ADDRESS``: the shared test cluster, connected to as a user
    connects to a running one; the plan file is the process pool's. (A local cluster started
    by the command, with its logging and its Ctrl-C, runs as a real process in
    tests/distributed/test_dask_sigint.py; ``weldpath plan`` runs as a process in
    tests/cli/test_plan_cli.py.)"""
    # the paper part with six of its joints (3 -> 7 among them): 15 legs instead of 105
    scene = get_scene("paper")
    rows = scene.joints.read_text(encoding="utf-8").splitlines()
    keep = [r for r in rows[1:] if r.split(",")[0] in ("1", "3", "5", "7", "9", "11")]
    joints = tmp_path / "joints.csv"
    joints.write_text("\n".join([rows[0], *keep]) + "\n", encoding="utf-8")
    # (serial_below=1: 15 legs go to the workers too, not planned in the main process)
    job = (
        "--mesh",
        scene.meshes[0],
        "--joints",
        joints,
        *COMMON[2:],
        "--set",
        "legs.serial_below=1",
    )
    address = dask_client.scheduler.address
    dask = run_cli(
        "plan", *job, "--executor", "dask", "--scheduler", address, "--out", tmp_path / "dask"
    )
    assert dask.returncode == 0, dask.stderr
    pool = run_cli("plan", *job, "--workers", "2", "--out", tmp_path / "pool")
    assert pool.returncode == 0, pool.stderr
    a, b = (json.loads((tmp_path / d / "plan.json").read_text()) for d in ("dask", "pool"))
    assert a["statistics"]["legs"]["planned"] > 0
    assert strip_timings(a) == strip_timings(b)
    assert "INFO" not in dask.stderr  # Dask's chatter stays quiet


def test_scheduler_needs_the_dask_executor(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        main(["plan", *COMMON, "--scheduler", "tcp://127.0.0.1:8786", "--out", str(tmp_path)]) == 2
    )
    assert "--executor dask" in capsys.readouterr().err


def test_without_the_extra_the_message_names_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(MissingDependencyError, match=r"weldpath\[dask\]"):
        require_distributed()
    assert main(["plan", *COMMON, "--executor", "dask", "--out", str(tmp_path)]) == 2
    assert 'pip install "weldpath[dask]"' in capsys.readouterr().err
