"""``straight``: the straight segment between the two joints, if it keeps the clearance.

Used when there is no workpiece mesh (pure sequencing of weld points) and as the cheapest
possible planner; it reports NO_PATH rather than returning a segment through the metal.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from weldpath.environment import Environment
from weldpath.local.base import PathResult, PathStatus, endpoint_status, polyline_length


@dataclass(frozen=True)
class StraightParams:
    """No parameters: the segment either keeps the clearance or it does not."""


def plan_straight(
    env: Environment,
    start: np.ndarray,
    goal: np.ndarray,
    params: StraightParams,
    rng: np.random.Generator,
) -> PathResult:
    t0 = time.perf_counter()
    a, b = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    bad = endpoint_status(env, a, b)
    if bad is not None:
        return PathResult.failed(bad, "straight", time.perf_counter() - t0)
    if env.checker.segment_clear(a, b, env.clearance):
        pts = np.stack([a, b])
        return PathResult(
            PathStatus.FOUND, pts, polyline_length(pts), time.perf_counter() - t0, "straight"
        )
    return PathResult.failed(PathStatus.NO_PATH, "straight", time.perf_counter() - t0)
