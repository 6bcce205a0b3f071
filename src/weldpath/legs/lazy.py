"""Lazy leg planning: plan only the legs an order uses.

For thousands of joints all pairs are far too many. Lazy mode plans each joint's nearest
neighbours first, then repeats: sequence on what is known (planned lengths, and for the other
pairs an estimate), plan the legs that order uses but that are not planned yet, until the order
uses only planned legs.

With straight-line estimates (valid lower bounds) the final order is as good on the true
matrix as on the lazy one, so an exact sequencer's optimum is the true optimum. With the
collision-aware estimates of :mod:`weldpath.legs.estimate` (the default for heuristic
sequencers on a mesh) far fewer rounds and detour legs are needed; bounds still use the
straight line.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from concurrent.futures import Executor
from typing import Any

from weldpath.environment import Environment
from weldpath.errors import ParameterError
from weldpath.legs.matrix import LegMatrix, Pair
from weldpath.legs.params import LegParams
from weldpath.legs.planning import plan_legs

log = logging.getLogger(__name__)


def refine_legs(
    env: Environment | None,
    legs: LegMatrix,
    used_pairs: Callable[[LegMatrix], list[Pair]],
    planner: str,
    planner_params: Any,
    seed: int,
    params: LegParams,
    executor: Executor | None = None,
    progress: bool = False,
) -> LegMatrix:
    """Plan the legs an order actually uses until all of them are planned.

    ``used_pairs(legs)`` sequences on the current matrix and returns the pairs the order uses.
    """
    for rounds in range(1, params.max_rounds + 1):
        todo = legs.unplanned(used_pairs(legs))
        legs.stats["lazy_rounds"] = rounds
        if not todo:
            return legs
        log.info("lazy round %d: %d legs of the order are not planned yet", rounds, len(todo))
        legs = plan_legs(
            env,
            legs.points,
            legs.ids,
            planner,
            planner_params,
            seed,
            params,
            pairs=todo,
            base=legs,
            executor=executor,
            progress=progress,
            label=f"legs, round {rounds + 1}",
        )
    raise ParameterError(
        f"lazy leg planning did not settle in {params.max_rounds} rounds; "
        "raise legs.max_rounds or use legs mode 'all'"
    )
