"""ACO / SO-ACO benchmark: the paper's 3 -> 7 query at N = M = 50 (Table 2) on the paper scene.

Reports the median wall and CPU time of ``--repeat`` seeded runs after a warm-up call, the lengths
found, and the Numba JIT compile time measured separately in a fresh process with an empty
cache (and the cache-load time of a second fresh process that reuses that cache).

Run: ``python benchmarks/bench_aco.py [--repeat 7]``; writes the "aco" section of BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import markdown_table, update_section

if TYPE_CHECKING:
    from weldpath.environment import Environment

START, GOAL = "3", "7"


def paper_env() -> Environment:
    from weldpath.environment import build_environment
    from weldpath.inputs import load_workpiece, read_joints
    from weldpath.scenes import get_scene

    scene = get_scene("paper")
    return build_environment(load_workpiece(list(scene.meshes)), read_joints(scene.joints))


def first_call() -> dict:
    """In this (fresh) process: time the first ACO and SO-ACO calls, then a second one."""
    import numpy as np

    from weldpath.local import plan_path

    env = paper_env()
    a, b = env.virtual_of(START).position, env.virtual_of(GOAL).position
    out = {}
    for name in ("aco", "so-aco"):
        t0 = time.perf_counter()
        plan_path(env, a, b, name, rng=np.random.default_rng(0))
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        plan_path(env, a, b, name, rng=np.random.default_rng(0))
        out[name] = {"first": first, "second": time.perf_counter() - t0}
    return out


def jit_times() -> tuple[dict, dict]:
    """(cold compile, warm cache load) first-call overheads from two fresh processes."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = []
        for _ in range(2):
            proc = subprocess.run(
                [sys.executable, __file__, "--first-call"],
                env=env,
                check=True,
                capture_output=True,
                text=True,
            )
            runs.append(json.loads(proc.stdout))
    return runs[0], runs[1]


def measure(repeat: int) -> list[dict]:
    import numpy as np

    from weldpath.local import plan_path

    env = paper_env()
    a, b = env.virtual_of(START).position, env.virtual_of(GOAL).position
    rows = []
    for name in ("aco", "so-aco"):
        plan_path(env, a, b, name, rng=np.random.default_rng(0))  # warm-up
        times, cpu, lengths, raw = [], [], [], []
        for seed in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            r = plan_path(env, a, b, name, rng=np.random.default_rng(seed))
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            lengths.append(r.length)
            raw.append(r.stats.get("aco_length", r.length))
        rows.append(
            {
                "planner": name,
                "median_s": statistics.median(times),
                "cpu_s": statistics.median(cpu),
                "min_s": min(times),
                "max_s": max(times),
                "lengths": lengths,
                "aco_lengths": raw,
                "cells": env.grid.n_cells,
                "shape": "x".join(map(str, env.grid.shape)),
            }
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--first-call", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.first_call:
        print(json.dumps(first_call()))
        return
    rows = measure(args.repeat)
    cold, warm = jit_times()
    table = []
    for r in rows:
        name = r["planner"]
        compile_s = cold[name]["first"] - cold[name]["second"]
        load_s = warm[name]["first"] - warm[name]["second"]
        lengths = sorted({round(x, 3) for x in r["lengths"]})
        table.append(
            [
                f"`{name}`",
                f"{r['median_s'] * 1000:.1f}",
                f"{r['cpu_s'] * 1000:.1f}",
                f"{r['min_s'] * 1000:.1f}-{r['max_s'] * 1000:.1f}",
                ", ".join(f"{x:g}" for x in lengths),
                f"{compile_s:.1f}",
                f"{load_s:.2f}",
            ]
        )
        print(
            f"{name}: median {r['median_s'] * 1000:.1f} ms, lengths {lengths}, "
            f"compile {compile_s:.1f} s, cache load {load_s:.2f} s"
        )
    body = (
        f"Paper scene, joints {START} -> {GOAL}, Table 2 parameters (N = M = 50), grid "
        f"{rows[0]['shape']} ({rows[0]['cells']:,} cells). Time: median wall and CPU time of "
        f"{args.repeat} seeded runs (seeds 0..) after a warm-up call, one core; the wall time "
        "is inflated when the machine is shared. SO-ACO includes its ACO run. "
        "JIT compile: extra time of the first call in a fresh process with an empty Numba cache "
        "(SO-ACO: the shortcut kernels, the colony being compiled already); cache load: the "
        "same in a second fresh process reusing that cache. The paper reports 56.2 s mean for "
        "ACO at N = M = 50 (Table 3).\n\n"
        + markdown_table(
            [
                "planner",
                "median (ms)",
                "CPU median (ms)",
                "range (ms)",
                "lengths found (mm)",
                "JIT compile (s)",
                "cache load (s)",
            ],
            table,
        )
        + "\n"
    )
    update_section("aco", "ACO and SO-ACO (paper section 4, 3 -> 7)", body)


if __name__ == "__main__":
    main()
