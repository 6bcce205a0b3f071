"""``so-aco``: the paper's ACO followed by its secondary optimisation (section 4.3).

The ant colony's grid route (6 axis moves of one cell) is handed to the shared shortcut
post-processor :func:`weldpath.local.shortcut.shortcut_path`, which pulls it tight with exact
line-of-sight tests. The reported time is ACO time + shortcut time, as in the paper's Table 3
where SO-ACO is always slightly slower than ACO on the same run.
"""

from __future__ import annotations

import numpy as np

from weldpath.environment import Environment
from weldpath.local.aco import AcoParams, plan_aco
from weldpath.local.base import PathResult, PathStatus
from weldpath.local.shortcut import shortcut_path


def plan_so_aco(
    env: Environment,
    start: np.ndarray,
    goal: np.ndarray,
    params: AcoParams,
    rng: np.random.Generator,
) -> PathResult:
    """ACO (same parameters, Table 2) then the secondary optimisation of its best route.

    ``stats`` keeps the ACO length (``aco_length``) and time (``aco_time_s``) beside the
    shortcut's own statistics; ``history`` is the colony's.
    """
    raw = plan_aco(env, start, goal, params, rng)
    if not raw.found:
        return PathResult(
            raw.status,
            raw.waypoints,
            raw.length,
            raw.time_s,
            "so-aco",
            raw.iterations,
            raw.history,
            dict(raw.stats),
        )
    return shortcut_result(env, raw)


def shortcut_result(env: Environment, raw: PathResult) -> PathResult:
    """SO-ACO result from a finished ACO result ``raw`` (used by the Table 3 experiment to
    shortcut the very run it reports for ACO)."""
    sc = shortcut_path(env, raw.waypoints)
    stats = {**raw.stats, **sc.stats(), "aco_length": raw.length, "aco_time_s": raw.time_s}
    return PathResult(
        PathStatus.FOUND,
        sc.waypoints,
        sc.length,
        raw.time_s + sc.time_s,
        "so-aco",
        raw.iterations,
        raw.history,
        stats,
    )
