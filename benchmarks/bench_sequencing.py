"""Sequencing benchmark: TSPLIB optima, scaling to 2000 nodes, the paper's 15 joints.

Run ``/work/venv/bin/python benchmarks/bench_sequencing.py [--quick]``; prints the tables and
rewrites the ``sequencing`` section of BENCHMARKS.md. Peers run in the same process: fast-tsp
(core dependency), elkai (LKH-2; non-commercial licence, so ``pip install elkai`` by hand for
the benchmark only, never a dependency) and OR-Tools guided local search
(``pip install -e .[bench]``); missing peers are skipped with a note.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import markdown_table, median_time, update_section
from weldpath.scenes.table1 import joint_array
from weldpath.sequencing import (
    FastTSPParams,
    ILSParams,
    SequenceProblem,
    gap,
    lower_bound,
    path_length,
    solve_sequence,
)
from weldpath.sequencing.tsplib import nint_matrix, read_coords

ROOT = Path(__file__).resolve().parent.parent
TSPLIB = ROOT / "tests" / "data" / "tsplib"
#: proven optima (TSPLIB's solutions file; tests/data/tsplib/SOURCE.md)
OPTIMA = {"eil51": 426, "berlin52": 7542, "st70": 675, "pr1002": 259045, "pr2392": 378032}
TABLE1 = joint_array()  #: the paper's Table 1, ids "1".."15"


def ortools_tour(dist: np.ndarray, seconds: float) -> list[int] | None:
    """Closed tour by OR-Tools routing with guided local search; None if not installed."""
    try:
        from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    except ImportError:
        return None
    n = dist.shape[0]
    scale = 10000.0 / max(float(dist.max()), 1e-12)
    ints = np.rint(dist * scale).astype(np.int64).tolist()
    manager = pywrapcp.RoutingIndexManager(n, 1, 0)
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(ints)
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    sp = pywrapcp.DefaultRoutingSearchParameters()
    sp.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    sp.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    sp.time_limit.FromMilliseconds(int(seconds * 1000))
    sol = routing.SolveWithParameters(sp)
    order, idx = [], routing.Start(0)
    while not routing.IsEnd(idx):
        order.append(manager.IndexToNode(idx))
        idx = sol.Value(routing.NextVar(idx))
    return order


def runs(fn: Callable[[int], float], seeds: int) -> tuple[list[float], float]:
    """Lengths over seeds and the median wall time."""
    lengths, times = [], []
    for s in range(seeds):
        t0 = time.perf_counter()
        lengths.append(fn(s))
        times.append(time.perf_counter() - t0)
    return lengths, statistics.median(times)


def fmt_gap(g: float) -> str:
    return f"{100 * g:+.2f} %"


def elkai_tour(dist: np.ndarray) -> list[int] | None:
    """LKH-2 through ``elkai`` (one run, its fixed seed); None if not installed.

    elkai is non-commercial (LKH's licence): a benchmark peer only, never a dependency.
    """
    try:
        import elkai
    except ImportError:
        return None
    tour = elkai.DistanceMatrix(np.rint(dist).astype(np.int64).tolist()).solve_tsp(runs=1)
    return [int(x) for x in tour[:-1]]


#: the classic fast recipe in the same search: 2-opt + Or-opt moves only (no 3-opt, no LK)
OR_OPT = ILSParams(engine="or-opt")


def tsplib_section(seeds: int, peer_s: float, names: list[str]) -> str:
    """Closed tours on nint matrices, gap to the proven optimum, all solvers in one run."""
    rows: list[list[object]] = []
    have_elkai = elkai_tour(np.array([[0.0, 1, 1], [1, 0, 1], [1, 1, 0]])) is not None
    for name in names:
        opt = OPTIMA[name]
        _, coords = read_coords(TSPLIB / f"{name}.tsp")
        d = nint_matrix(coords)
        n = len(d)
        p = SequenceProblem(d, tuple(map(str, range(n))), closed=True)
        big = n > 500
        k = min(seeds, 3) if big else seeds
        solvers: dict[str, tuple[Callable[[int], float], int]] = {
            "ils (default)": (lambda s, p=p: solve_sequence(p, "ils", rng=s).length, k),
            "ils engine or-opt (2-opt + Or-opt moves only, same kicks)": (
                lambda s, p=p: solve_sequence(p, "ils", OR_OPT, rng=s).length,
                k,
            ),
        }
        if not big:
            solvers["pso (Table 4)"] = (lambda s, p=p: solve_sequence(p, "pso", rng=s).length, k)
        solvers[f"fast-tsp {peer_s:g} s"] = (
            lambda s, p=p: solve_sequence(p, "fast-tsp", FastTSPParams(duration_s=peer_s)).length,
            k,
        )
        if have_elkai:
            solvers["elkai (LKH, 1 run)"] = (
                lambda s, d=d: path_length(d, elkai_tour(d) or [], True),
                1,  # fixed internal seed: every run is the same
            )
        if ortools_tour(d[:3, :3], 0.1) is not None:
            solvers[f"OR-Tools GLS {peer_s:g} s"] = (
                lambda s, d=d: path_length(d, ortools_tour(d, peer_s) or [], True),
                k,
            )
        ils_time = 0.0
        for label, (fn, count) in solvers.items():
            lengths, t = runs(fn, count)
            if label == "ils (default)":
                ils_time = t
            rows.append(row(name, label, lengths, opt, t))
            print(f"  {name}: {label} {statistics.median(lengths):.0f} in {t:.2f} s", flush=True)
        if big:  # fast-tsp again with the wall time the ILS took
            budget = max(1.0, round(ils_time))

            def fast(s: int, p: SequenceProblem = p, b: float = budget) -> float:
                return solve_sequence(p, "fast-tsp", FastTSPParams(duration_s=b)).length

            lengths, t = runs(fast, k)
            rows.append(row(name, f"fast-tsp {budget:g} s (the ILS's time)", lengths, opt, t))
    head = [
        "instance",
        "sequencer",
        "runs",
        "median length",
        "best",
        "median gap to optimum",
        "median time s",
    ]
    notes = []
    if not have_elkai:
        notes.append("elkai is not installed (`pip install elkai`, benchmark only): skipped.")
    if not any("OR-Tools" in str(r[1]) for r in rows):
        notes.append("OR-Tools is not installed (`pip install -e .[bench]`): its rows are skipped.")
    return markdown_table(head, rows) + "".join(f"\n\n{x}" for x in notes)


def row(name: str, label: str, lengths: list[float], opt: int, t: float) -> list[object]:
    """One TSPLIB table row: median and best length, median gap, median time."""
    med = statistics.median(lengths)
    return [
        name,
        label,
        len(lengths),
        f"{med:.0f}",
        f"{min(lengths):.0f}",
        fmt_gap(med / opt - 1),
        f"{t:.2f}",
    ]


def scaling_section(sizes: list[int]) -> str:
    """Random uniform instances (closed), gap to the 1-tree bound."""
    rows: list[list[object]] = []
    for n in sizes:
        pts = np.random.default_rng(n).random((n, 2)) * 1000.0
        p = SequenceProblem.from_points(pts, closed=True)
        t0 = time.perf_counter()
        lb = lower_bound(p)
        tb = time.perf_counter() - t0
        res = solve_sequence(p, "ils", rng=0)
        budget = max(1.0, round(res.time_s))
        ft = solve_sequence(p, "fast-tsp", FastTSPParams(duration_s=budget))
        rows.append(
            [
                n,
                "ils (default)",
                f"{res.length:.0f}",
                fmt_gap(gap(res.length, lb)),
                f"{res.time_s:.2f}",
                f"{res.stats['kicks']}",
            ]
        )
        rows.append(
            [
                n,
                f"fast-tsp {budget:g} s",
                f"{ft.length:.0f}",
                fmt_gap(gap(ft.length, lb)),
                f"{ft.time_s:.2f}",
                "-",
            ]
        )
        if n <= 1000:
            tour = ortools_tour(p.dist, budget)
            if tour is not None:
                lo = path_length(p.dist, tour, True)
                rows.append(
                    [
                        n,
                        f"OR-Tools GLS {budget:g} s",
                        f"{lo:.0f}",
                        fmt_gap(gap(lo, lb)),
                        f"{budget:.2f}",
                        "-",
                    ]
                )
        rows.append([n, "1-tree bound", f"{lb.value:.0f}", "-", f"{tb:.2f}", f"{lb.iterations} it"])
        print(f"  n={n} done", flush=True)
    head = ["n", "sequencer", "length", "gap to 1-tree bound", "time s", "kicks / iterations"]
    return markdown_table(head, rows)


def paper_section(seeds: int) -> str:
    """Table 1 joints: exact vs PSO vs the paper's figures."""
    p = SequenceProblem.from_points(TABLE1, ids=tuple(str(i) for i in range(1, 16)))
    t_exact, exact = median_time(lambda: solve_sequence(p, "exact"), repeat=5)
    pso = [solve_sequence(p, "pso", rng=s) for s in range(seeds)]
    big = [solve_sequence(p, "pso", {"particles": 500}, rng=s) for s in range(seeds)]
    ils = solve_sequence(p, "ils", ILSParams(exact_below=0), rng=0)
    lengths = [r.length for r in pso]
    hits = sum(r.length < exact.length + 1e-6 for r in pso)
    big_hits = sum(r.length < exact.length + 1e-6 for r in big)
    rows = [
        ["paper, PSO with collision-free legs", "599.72", "-", "-", "-"],
        ["paper sequence with straight legs", "595.10", "-", "-", "-"],
        ["exact (Held-Karp)", f"{exact.length:.2f}", "-", "proven", f"{t_exact:.4f}"],
        [
            f"pso Table 4 ({seeds} seeds)",
            f"mean {statistics.mean(lengths):.2f}",
            f"{min(lengths):.2f}",
            f"{hits}/{seeds}",
            f"{statistics.median(r.time_s for r in pso):.4f}",
        ],
        [
            f"pso 500 particles ({seeds} seeds)",
            f"mean {statistics.mean(r.length for r in big):.2f}",
            f"{min(r.length for r in big):.2f}",
            f"{big_hits}/{seeds}",
            f"{statistics.median(r.time_s for r in big):.4f}",
        ],
        [
            "ils (kernel, no exact shortcut)",
            f"{ils.length:.2f}",
            "-",
            "yes" if ils.length < exact.length + 1e-6 else "no",
            f"{ils.time_s:.4f}",
        ],
    ]
    seq = "-".join(exact.order_ids(p)[::-1])
    head = ["method", "length mm", "best", "optimum found", "time s"]
    return markdown_table(head, rows) + f"\n\nExact optimal order: {seq} (or its reverse)."


def main() -> None:
    """Run all sections and update BENCHMARKS.md."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer seeds, n up to 1000")
    args = ap.parse_args()
    seeds = 3 if args.quick else 5
    load = os.getloadavg()[0]  # the machine is shared: say how busy it was
    warm = SequenceProblem.from_points(TABLE1)
    solve_sequence(warm, "ils", {"exact_below": 0})  # JIT warm-up
    solve_sequence(warm, "ils", {"exact_below": 0, "engine": "or-opt"})
    print("TSPLIB ...", flush=True)
    names = list(OPTIMA) if not args.quick else ["eil51", "berlin52", "st70", "pr1002"]
    tsp = tsplib_section(seeds, peer_s=2.0, names=names)
    print(tsp)
    print("scaling ...", flush=True)
    scale = scaling_section([200, 1000] if args.quick else [200, 1000, 2000])
    print(scale)
    paper = paper_section(10 if args.quick else 30)
    print(paper)
    body = (
        f"Load average when the run started: {load:.1f} on {os.cpu_count()} cores "
        f"({os.getloadavg()[0]:.1f} when it ended).\n\n"
        + "### TSPLIB (closed tours, nint edges, gap to the proven optimum)\n\n"
        + "Optima 426 / 7542 / 675 / 259045 / 378032. Medians over seeds 0.. (5 runs, 3 on the "
        + "two large instances); `engine or-opt` is the same search with the classic 2-opt + "
        + "Or-opt moves only. Every solver runs in the same process, one after the other, for a "
        + "side-by-side comparison; times are wall seconds on the shared machine.\n\n"
        + tsp
        + "\n\n### Scaling: random uniform points in a 1000 x 1000 square, closed tours\n\n"
        + "fast-tsp and OR-Tools get the wall time ILS used (rounded, at least 1 s).\n\n"
        + scale
        + "\n\n### The paper's 15 joints (Table 1, straight legs, open path)\n\n"
        + paper
    )
    update_section("sequencing", "Weld sequencing", body)


if __name__ == "__main__":
    main()
