"""Ctrl-C with Dask (issue 19 item 7), as for the process pool (tests/trust/test_sigint.py): a
SIGINT to the whole process group of ``weldpath batch --executor dask`` (its local cluster's
workers included) exits 130 within 2 s with one line and no Dask traceback, leaves no worker
behind, and summarises the jobs that had finished."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tests.pipeline.scenes import write_clamp_scene
from tests.trust.test_sigint import _group_alive
from weldpath.cli.planning import GRID_LINE

pytestmark = pytest.mark.skipif(
    sys.platform == "win32" or not Path("/proc").is_dir(), reason="POSIX signals and /proc"
)


def _jobs(folder: Path) -> Path:
    """A quick job (the 6 clamp joints) and a slow one (40 joints, every leg planned)."""
    write_clamp_scene(folder)
    rng = np.random.default_rng(1)
    rows = ["id,x,y,z,nx,ny,nz"]
    while len(rows) <= 40:
        x, y = rng.uniform(-45, 45, 2)
        if abs(x) > 8:
            rows.append(f"s{len(rows)},{x:.2f},{y:.2f},2,0,0,1")
    (folder / "many.csv").write_text("\n".join(rows) + "\n")
    jobs = folder / "jobs.toml"
    jobs.write_text(
        "[[job]]\nname = 'quick'\nmeshes = ['plate.stl', 'clamp.stl']\njoints = 'joints.csv'\n"
        "[job.params]\nlocal = { planner = 'astar26' }\n"
        "[[job]]\nname = 'slow'\nmeshes = ['plate.stl', 'clamp.stl']\njoints = 'many.csv'\n"
        "[job.params]\nlegs = { mode = 'all' }\ngrid = { cell = 2.5 }\n"
    )
    return jobs


def _start(jobs: Path, out: Path) -> tuple[subprocess.Popen, list[str]]:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "weldpath.cli.main",
            "batch",
            str(jobs),
            "--out",
            str(out),
            "--executor",
            "dask",
            "--workers",
            "2",
            "--no-cache",
            "--no-progress",
            "--no-figures",
        ],
        env=dict(os.environ, PYTHONUNBUFFERED="1"),
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    lines: list[str] = []

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)

    threading.Thread(target=read, daemon=True).start()
    return proc, lines


def _interrupt(proc: subprocess.Popen) -> tuple[str, float]:
    sent = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the workers get it too
    try:
        _, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("hung after SIGINT")
    took = time.monotonic() - sent
    deadline = time.monotonic() + 2.0
    while _group_alive(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _group_alive(proc.pid) == [], "worker processes left behind"
    return err, took


def _one_line(err: str) -> None:
    assert "Traceback" not in err, err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith(GRID_LINE)]
    assert lines == ["weldpath: interrupted"], err


def test_dask_batch_interrupted_after_a_job(tmp_path: Path) -> None:
    jobs = _jobs(tmp_path / "scene")
    out = tmp_path / "out"
    proc, lines = _start(jobs, out)
    deadline = time.monotonic() + 120
    while not any(line.startswith("quick") for line in lines):
        assert proc.poll() is None, (lines, proc.stderr.read() if proc.stderr else "")
        assert time.monotonic() < deadline, "the quick job did not finish"
        time.sleep(0.05)
    err, took = _interrupt(proc)
    if proc.returncode == 0:  # (the slow job finished too: nothing to interrupt)
        pytest.skip("the whole batch finished before the signal")
    assert proc.returncode == 130, err
    _one_line(err)
    assert took < 2.0, f"exited {took:.2f} s after SIGINT"
    with open(out / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["job"], r["status"]) for r in rows] == [("quick", "planned")]
    assert (out / "quick" / "plan.json").is_file()
    assert not (out / "slow").exists()
    assert not [p for p in out.rglob("*") if ".tmp-" in p.name]


@pytest.mark.parametrize("delay", [0.5, 2.5])
def test_dask_batch_interrupted_while_the_cluster_starts(tmp_path: Path, delay: float) -> None:
    jobs = _jobs(tmp_path / "scene")
    proc, _ = _start(jobs, tmp_path / "out")
    time.sleep(delay)
    err, took = _interrupt(proc)
    assert proc.returncode == 130, err
    _one_line(err)
    assert took < 2.0, f"exited {took:.2f} s after SIGINT"


class _FakeCluster:
    """A stand-in for ``distributed.LocalCluster`` whose graceful close is interrupted."""

    def __init__(self, **kwargs: object) -> None:
        self.workers: dict[str, object] = {}
        self.closes: list[float | None] = []

    def close(self, timeout: float | None = None) -> None:
        self.closes.append(timeout)
        if len(self.closes) == 1:
            raise KeyboardInterrupt  # Ctrl-C during the graceful close


class _FakeClient:
    def __init__(self, cluster: _FakeCluster) -> None:
        self.cluster = cluster

    def __enter__(self) -> _FakeClient:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def wait_for_workers(self, n: int, timeout: float) -> None:
        return None


def test_ctrl_c_while_the_cluster_shuts_down_ends_the_workers_at_once(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Ctrl-C after the last task, during the local cluster's graceful close: the workers are
    ended at once and the cluster closed with the short timeout, as for a Ctrl-C during the
    jobs. (Before, the interrupted close was left to Dask's close at exit, which waited 10 s
    for the workers: a batch interrupted just after its last job took 10 s to exit.)"""
    import atexit
    import types

    from distributed.deploy import spec

    import weldpath.distributed.cluster as cluster_mod

    made: list[_FakeCluster] = []

    def local_cluster(**kwargs: object) -> _FakeCluster:
        made.append(_FakeCluster(**kwargs))
        return made[-1]

    fake = types.SimpleNamespace(LocalCluster=local_cluster, Client=_FakeClient)
    monkeypatch.setattr(cluster_mod, "require_distributed", lambda: fake)
    monkeypatch.setattr(cluster_mod, "interrupted", False)
    unregistered: list[object] = []
    monkeypatch.setattr(atexit, "unregister", unregistered.append)
    with pytest.raises(KeyboardInterrupt), cluster_mod.dask_client(n_workers=2):
        pass  # the jobs are done; the close that follows is interrupted
    assert made[0].closes == [None, 0.5]  # graceful, then the short close after the kill
    assert cluster_mod.interrupted  # so the executable exits at once
    assert unregistered == [spec.close_clusters]  # Dask's close at exit does not wait again
