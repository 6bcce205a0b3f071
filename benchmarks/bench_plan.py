"""End-to-end benchmark: ``weldpath demo`` on the paper and fixture scenes.

Every run is a fresh ``weldpath demo`` process (imports, grid, legs, sequencing, figures,
HTML), timed by wall clock:

* **first run**: empty Numba cache (``NUMBA_CACHE_DIR`` a new temp folder) and empty leg cache:
  compile time plus planning every leg;
* **cold legs**: Numba cache warm, leg cache empty: what a new part costs;
* **warm**: both caches warm (median of ``--repeat`` runs): re-running a job, e.g. with another
  sequencer.

Per-stage times come from the plan the run wrote. Run: ``python benchmarks/bench_plan.py
[--repeat N] [--local NAME]``; writes the "plan" section of BENCHMARKS.md.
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

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import markdown_table, update_section

SCENES = ("paper", "fixture")


def demo(scene: str, out: Path, env: dict[str, str], local: str | None) -> tuple[float, dict]:
    """Wall time of one ``weldpath demo`` process and its plan file."""
    cmd = [
        sys.executable,
        "-m",
        "weldpath.cli.main",
        "demo",
        "--scene",
        scene,
        "--out",
        str(out),
        "--json",
        "--no-progress",
    ]
    if local:
        cmd += ["--local", local]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"weldpath demo --scene {scene} failed:\n{r.stderr}")
    report = json.loads(r.stdout)
    plan = json.loads((out / "plan.json").read_text())
    return wall, {"report": report, "plan": plan}


def bench_scene(scene: str, repeat: int, local: str | None, tmp: Path) -> dict:
    base = dict(os.environ)
    legs_cache = tmp / f"legs-{scene}"
    first_env = {
        **base,
        "NUMBA_CACHE_DIR": str(tmp / f"numba-{scene}"),
        "WELDPATH_CACHE": str(tmp / f"legs-first-{scene}"),
    }
    first, _ = demo(scene, tmp / f"first-{scene}", first_env, local)
    cold_env = {**base, "WELDPATH_CACHE": str(legs_cache)}
    cold, cold_run = demo(scene, tmp / f"cold-{scene}", cold_env, local)
    warm_runs = [demo(scene, tmp / f"warm-{scene}-{k}", cold_env, local) for k in range(repeat)]
    warm = statistics.median(w for w, _ in warm_runs)
    plan = cold_run["plan"]
    rows = {r["what"]: r for r in cold_run["report"]["rows"]}
    pso = next(r for w, r in rows.items() if "PSO (seed" in w)
    return {
        "scene": scene,
        "first": first,
        "cold": cold,
        "warm": warm,
        "cold_times": plan["times"],
        "warm_times": warm_runs[-1][1]["plan"]["times"],
        "legs": plan["statistics"]["legs"],
        "length": plan["total_length"],
        "optimal": plan["optimal"],
        "sequence": "-".join(plan["sequence"]),
        "pso": pso["length"],
        "planner": plan["parameters"]["local"],
    }


def stage_text(times: dict) -> str:
    return ", ".join(f"{k} {v:.2f}" for k, v in times.items() if k != "total")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="warm runs per scene (median)")
    ap.add_argument("--local", help="local planner (default: weldpath's default)")
    ap.add_argument("--no-write", action="store_true", help="print only, keep BENCHMARKS.md")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="weldpath-bench-plan-") as d:
        results = [bench_scene(s, args.repeat, args.local, Path(d)) for s in SCENES]
    rows = [
        [
            r["scene"],
            r["planner"],
            f"{r['first']:.2f}",
            f"{r['cold']:.2f}",
            f"{r['warm']:.2f}",
            stage_text(r["cold_times"]),
            stage_text(r["warm_times"]),
            f"{int(r['legs']['legs'])} ({int(r['legs']['planned'])} planned, "
            f"{int(r['legs']['straight'])} straight)",
            f"{r['length']:.2f}",
            f"{r['pso']:.2f}",
        ]
        for r in results
    ]
    table = markdown_table(
        [
            "scene",
            "local planner",
            "first run s",
            "cold legs s",
            "warm s",
            "stages, cold legs (s)",
            "stages, warm (s)",
            "legs of the plan",
            "optimum mm",
            "PSO mm",
        ],
        rows,
    )
    body = (
        "`weldpath demo` end to end in a fresh process (imports, grid, legs, sequencing, "
        "plan.png, plan.html, convergence.png). *First run*: empty Numba and leg caches "
        "(includes JIT compilation); *cold legs*: Numba cache warm, leg cache empty; *warm*: "
        f"both warm, median of {args.repeat}. Stage times are those recorded in plan.json "
        "(the main plan; the demo's PSO comparison also plans the rest of the leg matrix, "
        "which is in the wall time only). The plan's legs are planned lazily (the exact "
        "sequencer proves the optimum); the PSO runs on the full matrix as in the paper.\n\n"
        + table
        + "\n"
    )
    print(body)
    if not args.no_write:
        update_section("plan", "End to end: weldpath demo", body)


if __name__ == "__main__":
    main()
