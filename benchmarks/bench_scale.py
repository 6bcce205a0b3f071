"""Scale benchmark: ``weldpath plan`` on the built-in car body (``biw``) at 100 to 4000 welds.

Each size is a fresh ``weldpath plan`` process on ``weldpath scene SCENE --welds N`` (the welds
inside closed sections skipped with ``--skip-unreachable``), with a warm Numba cache and an
empty leg cache. Reported per size: wall time, the stages recorded in the plan (grid and
coarse level, leg estimates, legs per lazy round, sequencing, bound), legs planned, the peak
memory of the whole process tree (sum of the proportional set sizes of weldpath and its
workers, sampled every 0.2 s; PSS counts pages shared after fork once), the gap to the lower
bound, and whether ``weldpath check`` passes. Draws ``docs/img/scale.png`` (log-log) and
writes the "scale" section of BENCHMARKS.md.

``--scene biw-closed`` runs the harder variant (closed sheets welded on both sides) and writes
its own section, "scale-closed", with the legs split into those the route uses and those
planned for the bound, and the route legs that cross a sheet (planned length at least 10 x
the straight line between their virtual joints). It draws no figure.

Run: ``python benchmarks/bench_scale.py [--sizes 100,300,1000,4000] [--workers N]
[--scene biw-closed]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import ROOT, markdown_table, update_section

TARGETS = {300: 120.0, 4000: 600.0}  #: seconds on 2 cores (issue: car bodies in minutes)
MEMORY_TARGET = 4 * 2**30


def tree_pss(pid: int) -> int:
    """Sum of the proportional set sizes of process ``pid`` and its children, bytes."""
    import psutil

    try:
        root = psutil.Process(pid)
        procs = [root, *root.children(recursive=True)]
    except psutil.Error:
        return 0
    total = 0
    for p in procs:
        try:
            total += p.memory_full_info().pss
        except psutil.Error:
            continue
    return total


def run_plan(cmd: list[str], env: dict[str, str]) -> tuple[float, int, subprocess.CompletedProcess]:
    """Wall time, peak tree memory and the finished process of ``cmd``."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    peak = [0]
    stop = threading.Event()

    def sample() -> None:
        while not stop.is_set():
            peak[0] = max(peak[0], tree_pss(proc.pid))
            stop.wait(0.2)

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    out, err = proc.communicate()
    wall = time.perf_counter() - t0
    stop.set()
    th.join()
    return wall, peak[0], subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def detours(plan: dict, factor: float = 10.0) -> dict:
    """Route legs at least ``factor`` x the straight line between their ends (across a sheet):
    count, median ratio, their share of the route length."""
    import numpy as np

    virtual = {j["id"]: j.get("virtual") for j in plan["joints"]}
    ratios, lengths = [], []
    for leg in plan["legs"]:
        a, b = virtual.get(leg["from"]), virtual.get(leg["to"])
        if a is None or b is None:
            continue
        straight = float(np.linalg.norm(np.subtract(a, b)))
        if straight > 0 and leg["length"] >= factor * straight:
            ratios.append(leg["length"] / straight)
            lengths.append(leg["length"])
    total = float(plan["total_length"]) or 1.0
    return {
        "count": len(ratios),
        "median_ratio": float(np.median(ratios)) if ratios else 0.0,
        "share": sum(lengths) / total,
    }


def bench_size(
    n: int, tmp: Path, workers: int | None, sets: tuple[str, ...] = (), scene: str = "biw"
) -> dict:
    scene_dir = tmp / f"scene-{scene}-{n}"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "weldpath.cli.main",
            "scene",
            scene,
            "--welds",
            str(n),
            "--out",
            str(scene_dir),
        ],
        check=True,
        capture_output=True,
    )
    meshes = sorted(scene_dir.glob("*.stl"))
    out = tmp / f"plan-{scene}-{n}"
    mesh_args = [a for m in meshes for a in ("--mesh", str(m))]
    cmd = [
        sys.executable,
        "-m",
        "weldpath.cli.main",
        "plan",
        *mesh_args,
        "--joints",
        str(scene_dir / "joints.csv"),
        "--out",
        str(out),
        "--skip-unreachable",
        "--json",
        "--no-progress",
    ]
    if workers:
        cmd += ["--set", f"legs.workers={workers}"]
    for kv in sets:
        cmd += ["--set", kv]
    env = {**os.environ, "WELDPATH_CACHE": str(tmp / f"cache-{scene}-{n}")}
    wall, peak, r = run_plan(cmd, env)
    if r.returncode != 0:
        raise SystemExit(f"weldpath plan ({n} welds) failed:\n{r.stderr[-3000:]}")
    plan = json.loads((out / "plan.json").read_text())
    chk = subprocess.run(
        [sys.executable, "-m", "weldpath.cli.main", "check", str(out / "plan.json")],
        capture_output=True,
        text=True,
        check=False,
    )
    st = plan["statistics"]
    rounds = st.get("leg_rounds", [])
    return {
        "n": n,
        "wall": wall,
        "peak": peak,
        "times": plan["times"],
        "rounds": rounds,
        "legs": st["legs"],
        "gap": plan.get("gap"),
        "length": plan["total_length"],
        "bound": plan.get("lower_bound"),
        "check": chk.returncode == 0,
        "unreachable": len(plan.get("unreachable", [])),
        "grid": st.get("environment", {}).get("cells"),
        "coarse": (st.get("coarse") or {}).get("time_s", 0.0),
        "relaxed": {k: v for k, v in st.get("legs", {}).items() if k.startswith("relaxed")},
        "escape": {k: v for k, v in st.get("legs", {}).items() if k.startswith("escape")},
        "ellipse": {k: v for k, v in st.get("legs", {}).items() if k.startswith("ellipse")},
        "detours": detours(plan),
    }


def plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns = [r["n"] for r in results]
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
    ax.loglog(ns, [r["wall"] for r in results], "o-", label="wall time, whole run")
    for key, style in (
        ("environment", "s--"),
        ("legs", "^--"),
        ("sequence", "v--"),
        ("estimates", "d:"),
        ("bound", "x:"),
    ):
        vals = [max(r["times"].get(key, 0.0), 1e-3) for r in results]
        ax.loglog(ns, vals, style, label=key)
    for n, t in TARGETS.items():
        ax.scatter([n], [t], marker="*", s=120, color="crimson", zorder=5)
    ax.scatter([], [], marker="*", s=120, color="crimson", label="target (2 cores)")
    ax.set_xlabel("welds on the car body")
    ax.set_ylabel("seconds")
    ax.set_title("weldpath plan on the biw scene, 2 cores")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="100,300,1000,4000", help="weld counts, comma-separated")
    ap.add_argument("--workers", type=int, help="leg workers (default: all cores)")
    ap.add_argument("--no-write", action="store_true", help="print only, keep BENCHMARKS.md")
    ap.add_argument(
        "--set", action="append", default=[], help="extra `weldpath plan --set` (repeatable)"
    )
    ap.add_argument(
        "--no-warm", action="store_true", help="skip the 20-weld run that warms the Numba cache"
    )
    ap.add_argument(
        "--scene",
        default="biw",
        choices=("biw", "biw-closed"),
        help="generated scene (default biw; biw-closed writes its own section)",
    )
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    if args.scene != "biw":
        closed_main(args, sizes)
        return
    # warm the Numba cache once so the sizes compare planning, not compilation
    with tempfile.TemporaryDirectory(prefix="weldpath-bench-scale-") as d:
        if not args.no_warm:
            bench_size(20, Path(d), args.workers)
        results = []
        for n in sizes:
            res = bench_size(n, Path(d), args.workers, tuple(args.set))
            print(
                f"{n} welds: {res['wall']:.1f} s, peak {res['peak'] / 2**30:.2f} GiB, "
                f"gap {100 * (res['gap'] or 0):.1f} %, bound {res['times'].get('bound', 0):.1f} s, "
                f"check {'ok' if res['check'] else 'FAIL'} {res['relaxed']}",
                flush=True,
            )
            results.append(res)
    rows = []
    for r in results:
        t = r["times"]
        per_round = ", ".join(f"{int(x['legs'])}/{x['time_s']:.1f}" for x in r["rounds"][:6])
        if len(r["rounds"]) > 6:
            rest = r["rounds"][6:]
            per_round += (
                f", +{len(rest)} rounds: {sum(int(x['legs']) for x in rest)}/"
                f"{sum(x['time_s'] for x in rest):.1f}"
            )
        rows.append(
            [
                r["n"],
                r["unreachable"],
                f"{r['wall']:.1f}",
                f"{t.get('environment', 0):.1f} ({r['coarse']:.1f})",
                f"{t.get('estimates', 0):.1f}",
                f"{t.get('legs', 0):.1f}",
                per_round,
                f"{t.get('sequence', 0):.1f}",
                f"{t.get('bound', 0):.1f}",
                f"{int(r['legs'].get('legs', 0))} ({int(r['legs'].get('planned', 0))} searched)",
                f"{r['peak'] / 2**30:.2f}",
                f"{100 * (r['gap'] or 0):.1f}",
                "pass" if r["check"] else "FAIL",
            ]
        )
    table = markdown_table(
        [
            "welds",
            "skipped (sealed)",
            "wall s",
            "grid + coarse (coarse) s",
            "estimates s",
            "legs s",
            "legs/s per lazy round",
            "sequence s",
            "bound s",
            "legs planned",
            "peak memory GiB",
            "gap %",
            "check",
        ],
        rows,
    )
    if not args.no_write:  # --no-write keeps the figure too
        plot(results, ROOT / "docs" / "img" / "scale.png")
    targets = "; ".join(f"{n} welds in at most {t / 60:.0f} min" for n, t in TARGETS.items())
    body = (
        "`weldpath plan --skip-unreachable` on `weldpath scene biw --welds N` (4.4 x 1.8 x 1.4 m "
        "body, 77,408 triangles, 91.5 M cells at 5 mm), one fresh process per size, Numba cache "
        "warm, leg cache empty. Targets: " + targets + ", peak memory at most 4 GiB. "
        "*Legs/s per lazy round*: legs needed and seconds of each planning round (round 1: each "
        "joint's nearest neighbours by the coarse estimate). *Gap*: to the 1-tree lower bound, "
        "which counts every unplanned pair at its straight-line length (a valid but loose bound "
        "on a car body, where welds on the two sides of a sheet are close as the crow flies). "
        "*Peak memory*: the whole process tree (PSS).\n\n" + table + "\n\n"
        "![scale](docs/img/scale.png)\n"
    )
    print(body)
    if not args.no_write:
        update_section("scale", "Scale: whole car bodies (biw scene)", body)


def _split_rounds(rounds: list[dict]) -> tuple[tuple[int, int, float], tuple[int, int, float]]:
    """((rounds, legs, seconds) for the route, the same for the bound) from ``leg_rounds``."""
    route = [r for r in rounds if not r["label"].startswith("legs for the bound")]
    bound = [r for r in rounds if r["label"].startswith("legs for the bound")]
    return (
        (len(route), sum(int(r["legs"]) for r in route), sum(r["time_s"] for r in route)),
        (len(bound), sum(int(r["legs"]) for r in bound), sum(r["time_s"] for r in bound)),
    )


def closed_main(args: argparse.Namespace, sizes: list[int]) -> None:
    """``--scene biw-closed``: run the sizes, print and write the "scale-closed" section."""
    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="weldpath-bench-scale-") as d:
        if not args.no_warm:
            bench_size(20, Path(d), args.workers, scene=args.scene)  # warm the Numba cache
        results = []
        for n in sizes:
            res = bench_size(n, Path(d), args.workers, tuple(args.set), args.scene)
            print(
                f"{n} welds: {res['wall']:.1f} s, peak {res['peak'] / 2**30:.2f} GiB, "
                f"gap {100 * (res['gap'] or 0):.1f} %, bound {res['times'].get('bound', 0):.1f} s, "
                f"check {'ok' if res['check'] else 'FAIL'} {res['detours']} {res['relaxed']}",
                flush=True,
            )
            results.append(res)
    load = tuple(max(a, b) for a, b in zip(load, os.getloadavg()))
    rows = []
    for r in results:
        t = r["times"]
        (rr, rl, rs), (br, bl, bs) = _split_rounds(r["rounds"])
        dt = r["detours"]
        esc = r["escape"]
        ell = r["ellipse"]
        rows.append(
            [
                r["n"],
                r["unreachable"],
                f"{r['wall']:.1f}",
                f"{t.get('environment', 0):.1f} ({r['coarse']:.1f})",
                f"{rs:.1f} ({rr} rounds, {rl} legs)",
                (
                    f"{esc.get('escape_time_s', 0):.1f} ({int(esc.get('escape_floods', 0))} "
                    f"floods, {int(esc.get('escape_raised', 0))} pairs)"
                    if esc
                    else "-"
                ),
                (
                    f"{ell.get('ellipse_time_s', 0):.1f} ({int(ell.get('ellipse_rounds', 0))} "
                    f"rounds, {int(ell.get('ellipse_floods', 0))} floods, "
                    f"{int(ell.get('ellipse_raised', 0))} raised)"
                    if ell
                    else "-"
                ),
                f"{bs:.1f} ({br} rounds, {bl} legs" + (f", {bs / bl:.2f} s each)" if bl else ")"),
                f"{t.get('sequence', 0):.1f}",
                f"{t.get('bound', 0):.1f}",
                f"{dt['count']} ({dt['median_ratio']:.0f}x, {100 * dt['share']:.0f} %)",
                f"{r['peak'] / 2**30:.2f}",
                f"{100 * (r['gap'] or 0):.1f}",
                "pass" if r["check"] else "FAIL",
            ]
        )
    table = markdown_table(
        [
            "welds",
            "skipped (sealed)",
            "wall s",
            "grid + coarse (coarse) s",
            "legs for the route s",
            "escape bounds s",
            "ellipse bounds s",
            "legs for the bound s",
            "sequence s",
            "bound s",
            "route legs across a sheet (median planned/straight, share of length)",
            "peak memory GiB",
            "gap %",
            "check",
        ],
        rows,
    )
    workers = f"{args.workers} leg workers" if args.workers else "leg workers on all cores"
    body = (
        f"`python benchmarks/bench_scale.py --scene biw-closed --sizes {args.sizes}`: "
        "`weldpath plan --skip-unreachable` on `weldpath scene biw-closed --welds N` (biw with "
        "the body sides closed behind the front doors and stiffeners welded from both sides "
        "under the roof, under the floor and inside the body sides; docs/scenes.md), same "
        f"protocol as the biw table above ({workers}, Numba warm, leg cache empty, one run per "
        "size). The machine was shared: load average up to "
        f"{max(load):.1f} on {os.cpu_count()} cores during the run, so wall times are high "
        "and noisy. *Legs for the route*: the lazy rounds the sequencer's orders need; *legs "
        "for the bound*: the `bound_rounds` rounds that plan the unplanned pairs the 1-tree "
        "rests on; *escape bounds*: the floods that raise unplanned detour pairs to their proven "
        "escape bounds first; *ellipse bounds*: then the rounds of one flood per pair the "
        "1-tree rests on (docs/lower-bound.md). *Across a sheet*: route legs planned at "
        "least 10 x their straight line.\n\n" + table + "\n"
    )
    print(body)
    if not args.no_write:
        update_section("scale-closed", "Scale: the harder body (biw-closed scene)", body)


if __name__ == "__main__":
    main()
