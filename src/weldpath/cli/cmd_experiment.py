"""``weldpath experiment``: reproduce the paper's experiments (``table3``: ACO vs SO-ACO)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from weldpath.cli.common import add_grid_args, add_input_args, build_env, load_inputs, print_json
from weldpath.errors import InputError
from weldpath.local.aco import PHEROMONE_PLACES, AcoParams


def _sizes(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"sizes must be integers like 5,10,20, got {text!r}"
        ) from None
    if not sizes or min(sizes) < 1:
        raise argparse.ArgumentTypeError(f"sizes must be integers >= 1, got {text!r}")
    return sizes


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {v}")
    return v


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "experiment",
        help="reproduce the paper's experiments (table3)",
        description="Reproduce an experiment of the paper and write its table and figure.",
    )
    exp = p.add_subparsers(
        dest="experiment", metavar="EXPERIMENT", required=True, parser_class=type(p)
    )
    t3 = exp.add_parser(
        "table3",
        help="ACO vs SO-ACO for N = M in a list of sizes (Table 3, Figure 7)",
        description="Run the paper's ACO and SO-ACO between two joints for "
        "N = M = each size, RUNS times each, and write table3.csv, table3.md "
        "and convergence.png (Figure 7). Uses the paper scene unless --mesh/"
        "--joints are given.",
    )
    add_input_args(t3)
    t3.add_argument(
        "--from",
        dest="start",
        default="3",
        metavar="ID",
        help="start joint id (default %(default)s)",
    )
    t3.add_argument(
        "--to", dest="goal", default="7", metavar="ID", help="goal joint id (default %(default)s)"
    )
    t3.add_argument(
        "--sizes",
        type=_sizes,
        default=(5, 10, 20, 30, 40, 50, 60),
        metavar="N,N,...",
        help="N = M values (default 5,10,20,30,40,50,60)",
    )
    t3.add_argument(
        "--runs", type=_positive, default=20, help="runs per size (default %(default)s)"
    )
    t3.add_argument("--seed", type=int, default=0, help="master seed (default %(default)s)")
    t3.add_argument(
        "--out",
        type=Path,
        default=Path("weldpath-table3"),
        metavar="DIR",
        help="output folder (default %(default)s)",
    )
    t3.add_argument(
        "--pheromone",
        choices=PHEROMONE_PLACES,
        default=AcoParams().pheromone,
        help="where the pheromone lives: on moves i -> j (edge, default) or on "
        "cells (node); see docs/aco.md",
    )
    t3.add_argument("--json", action="store_true", help="print the summary rows as JSON")
    t3.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_grid_args(t3)
    t3.set_defaults(run=run_table3_cmd)


def run_table3_cmd(args: argparse.Namespace) -> int:
    from weldpath.experiments.table3 import Table3Config, run_table3, write_table3

    if not args.mesh and not args.joints and not args.demo:
        args.demo = "paper"
    inputs = load_inputs(args)
    env = build_env(args, inputs)
    for jid in (args.start, args.goal):
        if jid not in env.ids:
            raise InputError(f"unknown joint id {jid!r}; the joints are {', '.join(env.ids)}")
    if args.start == args.goal:
        raise InputError("--from and --to must be different joints")
    config = Table3Config(
        start=args.start,
        goal=args.goal,
        sizes=args.sizes,
        runs=args.runs,
        seed=args.seed,
        base=AcoParams(pheromone=args.pheromone),
    )
    result = run_table3(env, config, progress=not args.no_progress)
    paths = write_table3(result, args.out)
    if args.json:
        print_json(
            [
                {
                    k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                    for k, v in row.items()
                }
                for row in result.rows
            ]
        )
        return 0
    print(
        f"Table 3: joints {args.start} -> {args.goal}, {args.runs} runs per size, seed {args.seed}"
    )
    print(
        f"{'N':>4} {'M':>4} {'method':<7} {'L mean':>9} {'L SD':>8} {'L min':>9} {'L max':>9} "
        f"{'t mean':>8} {'t max':>8} found"
    )
    for r in result.rows:
        print(
            f"{r['N']:>4} {r['M']:>4} {r['method']:<7} {r['length_mean']:>9.3f} "
            f"{r['length_sd']:>8.3f} {r['length_min']:>9.3f} {r['length_max']:>9.3f} "
            f"{r['time_mean']:>8.4f} {r['time_max']:>8.4f} {r['found']}/{r['runs']}"
        )
    for kind, path in paths.items():
        print(f"wrote {kind:<4} {path}")
    return 0
