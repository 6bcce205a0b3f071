"""The ``weldpath`` executable ends without Python's module teardown (cli.main's
_exit_without_teardown), but does everything an ordinary exit does first: it waits for
non-daemon threads, runs every atexit handler, flushes what was printed, and keeps the code."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = """
import atexit, sys, threading, time
from pathlib import Path
out = Path(sys.argv[1])
atexit.register(lambda: (out / "atexit").write_text("ran"))
def late():
    time.sleep(0.3)
    (out / "thread").write_text("ran")
threading.Thread(target=late).start()
sys.stdout.write("before ")  # left in the buffer: the exit must flush it
from weldpath.cli.main import cli
sys.argv = ["weldpath", *sys.argv[2:]]
cli()
"""


@pytest.mark.parametrize(
    ("args", "code"),
    [(("scene", "paper", "--out", "{out}/scene"), 0), (("check", "{out}/missing.json"), 2)],
)
def test_exit_runs_handlers_threads_and_keeps_the_code(
    tmp_path: Path, args: tuple[str, ...], code: int
) -> None:
    argv = [a.format(out=tmp_path) for a in args]
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(tmp_path), *argv],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == code, done.stderr
    assert done.stdout.startswith("before ")
    assert (tmp_path / "atexit").read_text() == "ran"
    assert (tmp_path / "thread").read_text() == "ran"
    if code == 0:
        assert len(done.stdout) > len("before ") and (tmp_path / "scene").is_dir()
    else:
        assert "plan file not found" in done.stderr


def test_a_profiler_still_gets_its_data(tmp_path: Path) -> None:
    """Under ``python -m cProfile`` (which writes its data after the program returns) the
    ordinary exit is kept, so the profile is written."""
    out = tmp_path / "run.prof"
    profiled = [sys.executable, "-m", "cProfile", "-o", str(out), "-m", "weldpath.cli.main"]
    done = subprocess.run(
        [*profiled, "check", str(tmp_path / "missing.json")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "plan file not found" in done.stderr  # (cProfile itself decides the exit code)
    assert out.is_file() and out.stat().st_size > 0
