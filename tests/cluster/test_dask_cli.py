"""``weldpath plan --executor dask``: the same plan file as the process pool, and a clear
message (exit 2) without the ``dask`` extra."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from tests.cli.helpers import run_cli
from tests.cluster.conftest import strip_timings

from weldpath.cli.main import main
from weldpath.distributed import require_distributed
from weldpath.errors import MissingDependencyError

COMMON = (
    "--demo",
    "paper",
    "--no-figures",
    "--no-cache",
    "--no-progress",
    "--set",
    "legs.mode=all",
)


def test_plan_on_a_local_dask_cluster_matches_the_pool(tmp_path: Path) -> None:
    dask = run_cli(
        "plan", *COMMON, "--executor", "dask", "--workers", "2", "--out", tmp_path / "dask"
    )
    assert dask.returncode == 0, dask.stderr
    pool = run_cli("plan", *COMMON, "--workers", "2", "--out", tmp_path / "pool")
    assert pool.returncode == 0, pool.stderr
    a, b = (json.loads((tmp_path / d / "plan.json").read_text()) for d in ("dask", "pool"))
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
