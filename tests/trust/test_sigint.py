"""Ctrl-C always works: SIGINT at seeded random moments (import, grid, legs on 1 and 2
workers, writing) exits 130 within 2 s with one line and no traceback, leaves no worker
behind, never a half-written or mixed output folder, a loadable cache, and a rerun succeeds.

Subprocesses (a real signal, a real pool), two at a time (the next starts when one is
judged); the scene is small and figures are off, so the 16 runs take about 15 s."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from tests.cli.helpers import run_cli
from tests.pipeline.scenes import write_clamp_scene

from weldpath.cli.planning import GRID_LINE

RUNS = 16
SEED = 20240  # the moments are random, but the same on every run of the suite


def _joints(path: Path, n: int = 24) -> None:
    rng = np.random.default_rng(0)
    rows = ["id,x,y,z,nx,ny,nz"]
    while len(rows) <= n:
        x, y = rng.uniform(-45, 45, 2)
        if abs(x) > 8:
            rows.append(f"j{len(rows)},{x:.2f},{y:.2f},2,0,0,1")
    path.write_text("\n".join(rows) + "\n")


def _command(folder: Path, out: Path, workers: int) -> list[str]:
    return [
        sys.executable,
        "-m",
        "weldpath.cli.main",
        "plan",
        "--mesh",
        str(folder / "plate.stl"),
        "--mesh",
        str(folder / "clamp.stl"),
        "--joints",
        str(folder / "many.csv"),
        "--out",
        str(out),
        "--no-figures",
        "--no-progress",
        "--no-straight-first",
        "--set",
        "legs.mode=all",
        "--set",
        "legs.serial_below=1",
        "--workers",
        str(workers),
        "--set",
        f"legs.cache_dir={str(folder / 'cache')!r}",
    ]


def _kernel_files() -> dict[str, int]:
    """Numba's cache files for weldpath's kernels, with their times: a run that leaves them as
    they were compiled nothing."""
    import numba

    import weldpath

    root = Path(getattr(numba.config, "CACHE_DIR", "") or Path(weldpath.__file__).parent)
    return {str(f): f.stat().st_mtime_ns for f in root.rglob("*.nb[ic]")}


def _group_alive(pgid: int) -> list[int]:
    """Processes still running in process group ``pgid`` (the run and its workers).

    Zombies are not counted: a worker killed at Ctrl-C has ended, and once the run has exited
    it waits only for init to reap it (this machine's init does so about once a second, so the
    wait for an empty group was 1-1.5 s per run, and it counted dead processes as left behind)."""
    alive = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:  # (ended meanwhile)
                continue
            # pid (comm) state ppid pgrp ...: comm may hold spaces and parentheses
            fields = stat[stat.rindex(")") + 2 :].split()
            if fields[0] not in ("Z", "X") and int(fields[2]) == pgid:
                alive.append(int(entry.name))
    return alive


def _cache(folder: Path) -> tuple[list[Path], list[Path]]:
    """The leg cache's files, and those being staged (``.NAME.npz.XXXX.npz``: written, then
    renamed into place, by a run; the run beside the one judged may be writing one now)."""
    files = sorted((folder / "cache").glob("*.npz"))
    return [f for f in files if not f.name.startswith(".")], [
        f for f in files if f.name.startswith(".")
    ]


def _consistent(out: Path, folder: Path, runs_going: bool = False) -> None:
    """The output folder is absent or one complete run; nothing staged is left over; every
    cache file loads. ``runs_going``: another run may be staging a cache file meanwhile (it
    was read half-written: an empty file, 1 run in 3 under load); once no run is going, none
    may be left."""
    leftovers = [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.tmp")]
    assert leftovers == []
    if out.exists():
        assert sorted(p.name for p in out.iterdir()) == [".weldpath-manifest.json", "plan.json"]
        json.loads((out / "plan.json").read_text())
        assert json.loads((out / ".weldpath-manifest.json").read_text())["files"] == ["plan.json"]
    files, staged = _cache(folder)
    for f in files:
        with np.load(f) as z:
            assert len(z["length"]) == len(z["offsets"]) - 1
    if not runs_going:
        assert staged == [], f"half-written cache files left behind: {staged}"


def _judge(
    k: int,
    workers: int,
    out: Path,
    delay: float,
    proc: subprocess.Popen,
    err: str,
    took: float,
    folder: Path,
    runs_going: bool,
) -> int:
    """Assert what one interrupted run must leave (``runs_going``: another run is still
    going); returns its exit code."""
    where = f"run {k}: delay {delay:.2f} s, {workers} workers: rc {proc.returncode}"
    assert "Traceback" not in err, f"{where}\n{err}"
    if proc.returncode == 0:  # the signal came after the work was done
        assert (out / "plan.json").is_file(), where
    else:
        assert proc.returncode == 130, f"{where}\n{err}"
        lines = [ln for ln in err.strip().splitlines() if not ln.startswith(GRID_LINE)]
        assert lines == ["weldpath: interrupted"], f"{where}\n{err}"
        assert took < 2.0, f"{where}: exited {took:.2f} s after SIGINT"
    deadline = time.monotonic() + 2.0
    while _group_alive(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _group_alive(proc.pid) == [], f"{where}: orphan processes"
    _consistent(out, folder, runs_going)
    return int(proc.returncode)


@pytest.mark.skipif(
    sys.platform == "win32" or not Path("/proc").is_dir(), reason="POSIX signals and /proc"
)
def test_sigint_at_random_moments(tmp_path: Path) -> None:
    folder = tmp_path / "scene"
    write_clamp_scene(folder)
    _joints(folder / "many.csv")
    rng = np.random.default_rng(SEED)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # a previous complete run in one of the folders: interrupted reruns must keep it whole
    prev = tmp_path / "out-prev"
    # moments are drawn over the length of a whole run. A run that compiles what a cold Numba
    # cache lacks is several times longer than the runs it sets the moments for (most signals
    # would come after them): then a second run is timed. (With a warm cache the first one is
    # the measure: a run less; 0.7 s.)
    kernels = _kernel_files()
    for _ in range(2):
        t0 = time.monotonic()
        subprocess.run(
            _command(folder, prev, 1), env=env, capture_output=True, check=True, timeout=120
        )
        whole = time.monotonic() - t0
        shutil.rmtree(folder / "cache")
        if _kernel_files() == kernels:  # (else it compiled, or another process did meanwhile)
            break
    # Python's own start-up (up to importing runpy and the first line of weldpath.cli.main)
    # runs no code of ours: a signal then gets Python's traceback whatever weldpath does, so
    # the earliest moment is a few times what that start-up takes here, under today's load
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-c", "import runpy, signal"], check=True, timeout=60)
    boot = max(0.25, 3.0 * (time.monotonic() - t0))
    # the 16 runs and their moments, drawn in order as always
    todo = []
    for k in range(RUNS):
        workers = 1 + k % 2
        out = prev if k % 4 == 0 else tmp_path / f"out-{k}"
        # a third of the moments in the start (imports), the rest in grid, legs, writing
        delay = float(
            rng.uniform(boot, max(boot, 0.55 * whole))
            if k % 3 == 0
            else rng.uniform(0.55 * whole, 0.95 * whole)
        )
        todo.append((k, workers, out, delay))
    # two runs at a time (each with its own moment): a run starts as soon as one of the two
    # is judged, not when both of a pair are, unless it writes into the folder of the one
    # still running (the runs into the previous complete run's folder never overlap)
    outcomes: list[int] = []
    running: list[tuple[int, int, Path, float, subprocess.Popen, float]] = []
    while todo or running:
        while todo and len(running) < 2 and all(r[2] != todo[0][2] for r in running):
            k, workers, out, delay = todo.pop(0)
            proc = subprocess.Popen(
                _command(folder, out, workers),
                env=env,
                text=True,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                start_new_session=True,
            )
            running.append((k, workers, out, delay, proc, time.monotonic()))
        run = min(running, key=lambda r: r[5] + r[3])  # the next moment due
        running.remove(run)
        k, workers, out, delay, proc, started = run
        time.sleep(max(0.0, started + delay - time.monotonic()))
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            pytest.fail(f"run {k} (delay {delay:.2f} s, {workers} workers) hung")
        took = time.monotonic() - sent
        outcomes.append(_judge(k, workers, out, delay, proc, err, took, folder, bool(running)))
    assert outcomes.count(130) >= RUNS // 3  # signals that came while working
    _consistent(prev, folder)  # (no run going: no staged cache file may be left)
    # a rerun succeeds, from exactly the legs the runs above cached (in this process, with its
    # pool of 2 worker processes). How many that is depends on where the signals fell under
    # the machine's load (none at all when every signal came before a leg was finished);
    # that the legs finished before a Ctrl-C are cached is tests/trust/test_cache_trust.py's
    stored = 0
    for f in _cache(folder)[0]:
        with np.load(f) as z:
            stored += len(z["length"])
    done = run_cli(*_command(folder, prev, 2)[3:], "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["legs"]["cached"] == stored
    _consistent(prev, folder)
