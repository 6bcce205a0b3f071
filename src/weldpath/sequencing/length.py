"""The length of a route over a leg matrix: the one definition every sequencer uses."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def route_length(d: np.ndarray, order: np.ndarray, closed: bool) -> float:  # pragma: no cover
    """Sum of ``d`` along ``order`` (int array), plus the leg back to ``order[0]`` when
    ``closed``."""
    s = 0.0
    for i in range(order.shape[0] - 1):
        s += d[order[i], order[i + 1]]
    if closed and order.shape[0] > 1:
        s += d[order[-1], order[0]]
    return s
