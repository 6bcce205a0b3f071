"""Instances for the sequencing tests: the paper's Table 1 joints, TSPLIB files, random ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from weldpath.scenes.table1 import PAPER_SEQUENCE as PAPER_SEQUENCE
from weldpath.scenes.table1 import TABLE1
from weldpath.sequencing import SequenceProblem
from weldpath.sequencing.tsplib import nint_matrix, read_coords

TSPLIB = Path(__file__).resolve().parent.parent / "data" / "tsplib"

# Straight-line optimum of the open path through Table 1 (the paper reports this order).
PAPER_OPTIMUM = 595.10
TSPLIB_OPTIMA = {"eil51": 426, "berlin52": 7542, "st70": 675}


def paper_problem() -> SequenceProblem:
    """The 15 joints of Table 1 with straight-line legs, open path, free ends."""
    return SequenceProblem.from_points(np.array(list(TABLE1.values())), ids=tuple(TABLE1))


def tsplib_problem(name: str) -> SequenceProblem:
    """A TSPLIB EUC_2D instance as a closed tour on nint distances."""
    _, coords = read_coords(TSPLIB / f"{name}.tsp")
    return SequenceProblem(
        nint_matrix(coords), tuple(str(i + 1) for i in range(len(coords))), closed=True
    )


def random_problem(
    n: int, seed: int, *, start: int | None = None, closed: bool = False, metric: bool = True
) -> SequenceProblem:
    """Random Euclidean (or random symmetric non-metric) instance."""
    rng = np.random.default_rng(seed)
    if metric:
        pts = rng.random((n, 2)) * 100.0
        return SequenceProblem.from_points(pts, start=start, closed=closed)
    a = rng.random((n, n)) * 100.0
    return SequenceProblem(
        np.triu(a, 1) + np.triu(a, 1).T, tuple(map(str, range(n))), start=start, closed=closed
    )
