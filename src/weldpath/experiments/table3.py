"""The paper's Table 3 (section 4.3): ACO versus SO-ACO for N = M in a list of sizes.

For every size ``s`` the colony runs with ``iterations = ants = s`` (other parameters from
Table 2) ``runs`` times between two joints; SO-ACO is the secondary optimisation of *the same*
ACO run, and its time is the ACO time plus the shortcut time, which is how the paper's table
reads (SO-ACO is always ~0.1 s slower than ACO on the same row).

Run ``r`` of size ``s`` draws from ``np.random.SeedSequence(seed, spawn_key=(s, r))``, the
child a two-level ``spawn`` tree would give: runs are independent, and any (size, run) can be
reproduced alone, whatever other sizes are in the list.
"""

from __future__ import annotations

import logging
import math
import statistics
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from weldpath.environment import Environment
from weldpath.inputs import Workpiece
from weldpath.local.aco import AcoParams, plan_aco
from weldpath.local.so_aco import shortcut_result
from weldpath.outputs.atomic import atomic_write_text

log = logging.getLogger(__name__)

#: Paper sizes (N = M) of Table 3.
PAPER_SIZES: tuple[int, ...] = (5, 10, 20, 30, 40, 50, 60)
#: Columns of ``table3.csv`` (the paper's, plus the runs that found a path).
COLUMNS: tuple[str, ...] = (
    "N",
    "M",
    "method",
    "length_mean",
    "length_sd",
    "length_min",
    "length_max",
    "time_mean",
    "time_sd",
    "time_min",
    "time_max",
    "runs",
    "found",
)


@dataclass(frozen=True)
class Table3Config:
    """What to run: joints, sizes, repetitions, seed and the Table 2 parameters."""

    start: str = "3"
    goal: str = "7"
    sizes: tuple[int, ...] = PAPER_SIZES
    runs: int = 20
    seed: int = 0
    base: AcoParams = field(default_factory=AcoParams)


@dataclass(frozen=True)
class RunRecord:
    """One ACO run and its secondary optimisation."""

    size: int
    run: int
    aco_length: float
    aco_time_s: float
    so_length: float
    so_time_s: float
    dead_ants: float
    history: dict[str, list[float]]
    aco_waypoints: np.ndarray
    so_waypoints: np.ndarray


@dataclass(frozen=True)
class Table3Result:
    """All runs plus the summary rows (one per size and method)."""

    config: Table3Config
    records: tuple[RunRecord, ...]
    rows: tuple[dict[str, float | int | str], ...]
    start_position: np.ndarray
    goal_position: np.ndarray
    workpiece: Workpiece | None = None
    joints: dict[str, np.ndarray] = field(default_factory=dict)


def run_seed(seed: int, size: int, run: int) -> np.random.SeedSequence:
    """The seed sequence of run ``run`` at size ``size``."""
    return np.random.SeedSequence(seed, spawn_key=(int(size), int(run)))


def warm_up(env: Environment, start: np.ndarray, goal: np.ndarray) -> None:
    """Compile (or load from cache) the colony and shortcut kernels so no run pays for it."""
    raw = plan_aco(env, start, goal, AcoParams(iterations=1, ants=1), np.random.default_rng(0))
    if raw.found:
        shortcut_result(env, raw)


def run_table3(env: Environment, config: Table3Config, progress: bool = False) -> Table3Result:
    """Run every (size, run) of ``config`` in ``env``; ``progress`` shows a tqdm bar on stderr."""
    a = env.virtual_of(config.start).position
    b = env.virtual_of(config.goal).position
    warm_up(env, a, b)
    from tqdm import tqdm

    bar = tqdm(
        total=len(config.sizes) * config.runs,
        unit="run",
        desc="table3",
        file=sys.stderr,
        disable=not progress,
        leave=False,
    )
    records = []
    try:
        for size in config.sizes:
            params = replace(config.base, iterations=int(size), ants=int(size))
            for r in range(config.runs):
                rng = np.random.default_rng(run_seed(config.seed, size, r))
                raw = plan_aco(env, a, b, params, rng)
                so = shortcut_result(env, raw) if raw.found else raw
                so_len = so.length if raw.found else math.inf
                records.append(
                    RunRecord(
                        int(size),
                        r,
                        raw.length,
                        raw.time_s,
                        so_len,
                        so.time_s,
                        raw.stats.get("dead_ants", 0.0),
                        raw.history,
                        raw.waypoints,
                        so.waypoints,
                    )
                )
                bar.set_postfix_str(f"N=M={size} ACO {raw.length:.0f} SO {so_len:.1f}")
                bar.update()
    finally:
        bar.close()
    rows = summarise(records, config.sizes)
    joints = {j.id: j.position.copy() for j in env.joints if j.id in (config.start, config.goal)}
    return Table3Result(
        config, tuple(records), tuple(rows), a.copy(), b.copy(), env.workpiece, joints
    )


def _stats(values: Sequence[float]) -> tuple[float, float, float, float]:
    """Mean, sample SD (n - 1), min, max of the finite values (nan when there are none)."""
    v = [x for x in values if math.isfinite(x)]
    if not v:
        return math.nan, math.nan, math.nan, math.nan
    sd = statistics.stdev(v) if len(v) > 1 else 0.0
    return statistics.fmean(v), sd, min(v), max(v)


def summarise(
    records: Sequence[RunRecord], sizes: Sequence[int]
) -> list[dict[str, float | int | str]]:
    """One row per size and method with the paper's columns (lengths mm, times s)."""
    rows: list[dict[str, float | int | str]] = []
    for size in sizes:
        rec = [r for r in records if r.size == size]
        for method, lengths, times in (
            ("ACO", [r.aco_length for r in rec], [r.aco_time_s for r in rec]),
            ("SO-ACO", [r.so_length for r in rec], [r.so_time_s for r in rec]),
        ):
            lm, ls, lmin, lmax = _stats(lengths)
            tm, ts, tmin, tmax = _stats(times)
            rows.append(
                {
                    "N": int(size),
                    "M": int(size),
                    "method": method,
                    "length_mean": lm,
                    "length_sd": ls,
                    "length_min": lmin,
                    "length_max": lmax,
                    "time_mean": tm,
                    "time_sd": ts,
                    "time_min": tmin,
                    "time_max": tmax,
                    "runs": len(rec),
                    "found": sum(math.isfinite(x) for x in lengths),
                }
            )
    return rows


def _fmt(v: float | int | str, digits: int) -> str:
    if isinstance(v, str | int):
        return str(v)
    return "-" if not math.isfinite(v) else f"{v:.{digits}f}"


def table3_csv(rows: Sequence[dict[str, float | int | str]]) -> str:
    """CSV text with :data:`COLUMNS` (full precision, ``nan`` where no run found a path)."""
    out = [",".join(COLUMNS)]
    for row in rows:
        out.append(
            ",".join(repr(row[c]) if isinstance(row[c], float) else str(row[c]) for c in COLUMNS)
        )
    return "\n".join(out) + "\n"


def table3_markdown(result: Table3Result) -> str:
    """The table laid out like the paper's Table 3, with what was run above it."""
    cfg = result.config
    p = cfg.base
    head = (
        f"Joints {cfg.start} -> {cfg.goal}, {cfg.runs} runs per size, seed {cfg.seed}; "
        f"alpha={p.alpha:g}, beta={p.beta:g}, rho={p.rho:g}, Q={p.q:g}, "
        f"initial pheromone {p.initial_pheromone:g} (Table 2), pheromone on "
        f"{'moves' if p.pheromone == 'edge' else 'cells'}; N = iterations, M = ants. "
        "Lengths in mm, times in s (SO-ACO time = ACO time + shortcut time). "
        "SD is the sample standard deviation.\n\n"
    )
    lines = [
        "| N | M | Method | L mean | L SD | L min | L max | t mean | t SD | t min | t max "
        "| found |",
        "|" + "---|" * 12,
    ]
    for row in result.rows:
        cells = [row["N"], row["M"], row["method"]]
        cells += [_fmt(row[c], 3) for c in ("length_mean", "length_sd", "length_min", "length_max")]
        cells += [_fmt(row[c], 4) for c in ("time_mean", "time_sd", "time_min", "time_max")]
        cells.append(f"{row['found']}/{row['runs']}")
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return head + "\n".join(lines) + "\n"


def convergence_size(sizes: Sequence[int]) -> int:
    """The size whose first run is drawn as Figure 7: 50 (the paper's) if run, else the largest."""
    return 50 if 50 in sizes else max(sizes)


def figure_run(result: Table3Result) -> RunRecord:
    """The run drawn in Figures 6, 7 and 9: the first of :func:`convergence_size`."""
    size = convergence_size(result.config.sizes)
    return next(r for r in result.records if r.size == size)


def convergence_series(result: Table3Result) -> tuple[int, dict[str, list[float]]]:
    """Figure 7 data: iteration-best, iteration-mean and best-so-far of the figure run."""
    rec = figure_run(result)
    size = rec.size
    best = rec.history.get("best", [])
    so_far = np.minimum.accumulate(np.asarray(best, dtype=np.float64)).tolist() if best else []
    return size, {
        "best ant of the iteration": list(best),
        "mean of the ants that arrived": list(rec.history.get("mean", [])),
        "best so far": so_far,
    }


def write_table3(result: Table3Result, out: str | Path) -> dict[str, Path]:
    """Write ``table3.csv``, ``table3.md``, ``convergence.png`` (Figure 7) and ``paths.png``
    (Figures 6 and 9: the figure run's ACO and SO-ACO paths) into ``out`` atomically."""
    from weldpath.plotting.aco_paths import plot_local_paths
    from weldpath.plotting.convergence import plot_convergence

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "csv": out / "table3.csv",
        "md": out / "table3.md",
        "png": out / "convergence.png",
        "paths": out / "paths.png",
    }
    atomic_write_text(paths["csv"], table3_csv(result.rows))
    atomic_write_text(paths["md"], table3_markdown(result))
    size, series = convergence_series(result)
    cfg = result.config
    plot_convergence(
        series,
        paths["png"],
        title=f"ACO convergence, joints {cfg.start} -> {cfg.goal}, N = M = {size} "
        f"(run 0, seed {cfg.seed})",
        ylabel="ant path length (mm)",
    )
    rec = figure_run(result)
    routes = {}
    if rec.aco_waypoints.size:
        routes = {
            f"ACO {rec.aco_length:.0f} mm (Fig. 6)": rec.aco_waypoints,
            f"SO-ACO {rec.so_length:.2f} mm (Fig. 9)": rec.so_waypoints,
        }
    ends = {"start (virtual)": result.start_position, "goal (virtual)": result.goal_position}
    plot_local_paths(
        result.workpiece,
        routes or {"no path": np.stack(list(ends.values()))},
        result.joints or ends,
        paths["paths"],
        title=f"Joints {cfg.start} -> {cfg.goal}, N = M = {rec.size}, run 0, seed {cfg.seed}",
    )
    log.info("table3 written to %s", out)
    return paths
