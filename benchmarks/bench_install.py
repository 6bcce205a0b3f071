"""README command 1 from scratch: `pip install .` in a fresh venv, then the first `weldpath demo`.

For each wheel (plain setuptools, ``WELDPATH_BUILD_KERNELS=0``; and with the demo's kernels
compiled at install, tools/build_backend/weldpath_build.py) a fresh clone of HEAD and a fresh
venv: the install's wall time, then ``weldpath demo`` twice with an empty leg cache, how many
compiled kernel files the wheel shipped and the first demo added (0: it compiled nothing), and
then the first ``weldpath demo --scene biw`` (a 300-weld car body: what it compiles on top).
pip's download cache is used as it is (warm after the first install on a machine).

Usage: ``python benchmarks/bench_install.py [--no-write]``; writes the "install" section.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import ROOT, markdown_table, update_section


def _kernel_files(venv: Path) -> int:
    site = next((venv / "lib").glob("python*/site-packages/weldpath"))
    return sum(1 for f in site.rglob("*") if f.suffix in (".nbi", ".nbc"))


def _timed(cmd: list[str], env: dict[str, str], cwd: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, cwd=cwd, check=True, capture_output=True)
    return time.perf_counter() - t0


def measure(kernels: bool, tmp: Path) -> list[object]:
    repo, venv = tmp / "repo", tmp / "venv"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(repo)], check=True)
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = str(venv / "bin" / "python")
    env = {**os.environ, "WELDPATH_BUILD_KERNELS": "1" if kernels else "0"}
    env.pop("NUMBA_CACHE_DIR", None)
    env.pop("PYTHONPATH", None)
    subprocess.run([py, "-m", "pip", "install", "-q", "--upgrade", "pip"], env=env, check=True)
    install = _timed([py, "-m", "pip", "install", "-q", "."], env, repo)
    shipped = _kernel_files(venv)
    env["WELDPATH_CACHE"] = str(tmp / "legs")
    demo = [str(venv / "bin" / "weldpath"), "demo", "--out", str(tmp / "demo")]
    first = _timed(demo, env, tmp)
    added = _kernel_files(venv) - shipped
    second = _timed(demo, env, tmp)
    body = [*demo[:2], "--scene", "biw", "--no-figures", "--out", str(tmp / "biw")]
    biw = _timed(body, env, tmp)  # after the paper demos: what a car body adds
    name = "with compiled kernels" if kernels else "plain (`WELDPATH_BUILD_KERNELS=0`)"
    return [
        name,
        f"{install:.1f}",
        f"{first:.1f}",
        f"{second:.1f}",
        f"{install + first:.1f}",
        f"{biw:.1f}",
        shipped,
        added,
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args()
    rows = []
    for kernels in (False, True):
        with tempfile.TemporaryDirectory(prefix="weldpath-install-") as tmp:
            rows.append(measure(kernels, Path(tmp)))
            print(rows[-1], flush=True)
    load = os.getloadavg()[0]
    table = markdown_table(
        [
            "wheel",
            "`pip install .` s",
            "first demo s",
            "second demo s",
            "install + first demo s",
            "then first `demo --scene biw` s",
            "kernel files shipped",
            "added by the first demo",
        ],
        rows,
    )
    print(table)
    if not args.no_write:
        body = (
            "`python benchmarks/bench_install.py`: a fresh clone of HEAD and a fresh venv per "
            "row, `pip install .` (pip's download cache as it is), then `weldpath demo` twice "
            "with an empty leg cache, then `weldpath demo --scene biw --no-figures`; the rows one "
            f"after the other, load {load:.1f} at the end."
            "\n\n" + table + "\n"
        )
        update_section("install", "First run after `pip install .` (issue 18 item 6)", body)


if __name__ == "__main__":
    main()
