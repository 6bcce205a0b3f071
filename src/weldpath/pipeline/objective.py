"""What the sequencer minimises: route length (the paper's, default) or motion time.

``objective = "time"`` (``weldpath plan --objective time``, ``[plan] objective``) sequences on
the *time matrix* instead of the length matrix: a planned leg costs the motion time along its
waypoints under the ``[robot]`` TCP limits (:func:`weldpath.robot.cycle_time.polyline_time`),
and a pair not planned yet (lazy mode, capped searches) costs the rest-to-rest time of the
straight segment between its end points, :func:`~weldpath.robot.cycle_time.stop_time`.

That straight-segment time is a valid lower bound of the time of any leg between the two
points, so the plan's bound (the exact optimum or the 1-tree bound, computed on the matrix of
lower bounds as for length) bounds time. The argument: under every model of
:mod:`weldpath.robot.cycle_time` (stop at corners, or blends) the TCP moves along a curve from
``a`` to ``b``, starting and ending at rest, with the speed, tangential acceleration (and jerk)
along the curve within the limits. Its arc-length motion is a one-dimensional rest-to-rest move
over the curve's length ``L >= |b - a|``, which takes at least the time-optimal rest-to-rest
time ``stop_time(L)``; and ``stop_time`` is non-decreasing in the distance. So every leg takes
at least ``stop_time(|b - a|)`` (tested on random polylines, tests/pipeline/test_objective.py).

With a robot arm (``--robot``) the time objective is the arm's (:class:`ArmTimeSolver`): a
pair costs the least time any joint motion between the two welds' usable joint vectors can
take (each axis alone, rest to rest, at its URDF limits), a valid lower bound of the leg's
``motion_s`` whichever configurations the route then chooses and whichever path the arm
takes, approach and retract included. The joint paths are planned only after sequencing,
so the order minimises that bound; the bound of the order is recorded as
``statistics.arm.legs.objective_bound_s`` and the summed ``motion_s`` beside it.

Approach, retract, weld and gun times do not depend on the order, so minimising the legs' time
minimises the cycle time; the cycle time's bound is the legs' bound plus those constants.
"""

from __future__ import annotations

import dataclasses
import logging
from typing import Any

import numpy as np

from weldpath.legs.matrix import LegMatrix, Pair
from weldpath.model.plan import Objective, Plan
from weldpath.model.statistics import ArmLegStats
from weldpath.pipeline.route import Route
from weldpath.pipeline.solver import Solver
from weldpath.robot.cycle_time import polyline_time, stop_time_array
from weldpath.robot.params import RobotParams

log = logging.getLogger(__name__)

OBJECTIVES = ("length", "time")  #: names of ``[plan] objective``
UNITS = {"length": "mm", "time": "s"}


def time_matrix(
    legs: LegMatrix, robot: RobotParams, memo: dict[Pair, tuple[np.ndarray, float]] | None = None
) -> LegMatrix:
    """``legs`` with every length replaced by a time, seconds: planned legs by the motion time
    along their waypoints, straight and unplanned pairs by the straight rest-to-rest time (a
    lower bound, see the module docstring), estimates likewise; ``inf`` stays ``inf``.
    ``memo`` keeps the times of planned paths between calls (lazy rounds add paths)."""
    memo = {} if memo is None else memo
    t = stop_time_array(legs.dist, robot)
    for pair, path in legs.paths.items():
        hit = memo.get(pair)
        if hit is None or hit[0] is not path:
            hit = (path, polyline_time(path, robot))
            memo[pair] = hit
        t[pair] = t[pair[::-1]] = hit[1]
    estimate = None if legs.estimate is None else stop_time_array(legs.estimate, robot)
    return dataclasses.replace(legs, dist=t, estimate=estimate)


class TimeSolver(Solver):
    """:class:`~weldpath.pipeline.solver.Solver` on the time matrix: orders, results and
    bounds are in seconds of leg motion."""

    def __init__(self, route: Route, p: Any, seed: int, lower_bounds: bool = True) -> None:
        super().__init__(route, p, seed, lower_bounds)
        self._memo: dict[Pair, tuple[np.ndarray, float]] = {}
        self._view: tuple[LegMatrix, tuple[int, int, int], LegMatrix] | None = None

    def times(self, legs: LegMatrix) -> LegMatrix:
        """The time view of ``legs`` (rebuilt when legs were planned since the last call)."""
        key = (len(legs.paths), int(legs.exact.sum()), len(legs.avoid))
        if self._view is None or self._view[0] is not legs or self._view[1] != key:
            self._view = (legs, key, time_matrix(legs, self.p.robot, self._memo))
        return self._view[2]

    def view(self, legs: LegMatrix) -> LegMatrix:
        """Problems and bounds (inherited) are built on the time view of ``legs``."""
        return self.times(legs)


class ArmTimeSolver(Solver):
    """:class:`~weldpath.pipeline.solver.Solver` on the robot arm's motion times: every pair
    with a collision-free TCP leg (or not planned yet) costs the arm's time lower bound
    between the two welds' usable joint vectors
    (:func:`weldpath.pipeline.arm_legs.arm_time_matrix`), a pair without a leg ``inf``. The
    joint paths themselves exist only after sequencing, so this is the bound, not the time:
    orders, results and bounds are seconds of arm motion that the legs' ``motion_s`` can only
    exceed."""

    def __init__(
        self, route: Route, p: Any, seed: int, lower_bounds: bool, arm_times: np.ndarray
    ) -> None:
        super().__init__(route, p, seed, lower_bounds)
        self.arm_times = arm_times

    def view(self, legs: LegMatrix) -> LegMatrix:
        dist = np.where(np.isfinite(legs.dist), self.arm_times, np.inf)
        est = legs.estimate
        estimate = None if est is None else np.where(np.isfinite(est), self.arm_times, np.inf)
        return dataclasses.replace(legs, dist=dist, estimate=estimate)


def make_solver(
    route: Route, p: Any, seed: int, lower_bounds: bool = True, arm: Any = None
) -> Solver:
    """The solver for ``p.objective``; with ``arm`` (the run's
    :class:`~weldpath.pipeline.arm.ArmStage`) the time objective is the arm's
    (:class:`ArmTimeSolver`)."""
    if getattr(p, "objective", "length") == "time":
        if arm is not None:
            from weldpath.pipeline.arm_legs import arm_time_matrix

            return ArmTimeSolver(route, p, seed, lower_bounds, arm_time_matrix(arm, route.ids))
        return TimeSolver(route, p, seed, lower_bounds)
    return Solver(route, p, seed, lower_bounds)


def record_objective(
    plan: Plan, objective: str, bound: float, optimal: bool, arm: bool = False
) -> Plan:
    """``plan`` with its :class:`~weldpath.model.plan.Objective` (total, bound, optimality in
    the objective's unit). Under the time objective the length fields ``lower_bound`` and
    ``optimal`` are cleared: the order was not chosen for length, and ``bound`` is seconds.
    With ``arm`` (sequenced by :class:`ArmTimeSolver`) the objective block keeps the TCP leg
    times' total without a bound (``bound`` bounds the arm's motion, not those), and
    ``statistics.arm.legs`` records ``objective_bound_s``: a lower bound of the summed
    ``motion_s`` of any order."""
    if objective == "time" and arm:
        total = float(sum(leg.time_s or 0.0 for leg in plan.legs))
        stats = plan.statistics
        if stats.arm is not None:
            legs = dataclasses.replace(
                stats.arm.legs or ArmLegStats(),
                objective="arm motion time (lower bounds between the welds' joint vectors)",
                objective_bound_s=float(bound),
            )
            stats = dataclasses.replace(stats, arm=dataclasses.replace(stats.arm, legs=legs))
        obj = Objective("time", "s", total, None, None)
        return dataclasses.replace(
            plan, objective=obj, lower_bound=None, optimal=None, stated_gap=None, statistics=stats
        )
    if objective == "time":
        total = float(sum(leg.time_s or 0.0 for leg in plan.legs))
        obj = Objective("time", "s", total, bound, optimal)
        return dataclasses.replace(
            plan, objective=obj, lower_bound=None, optimal=None, stated_gap=None
        )
    return dataclasses.replace(
        plan, objective=Objective("length", "mm", plan.total_length, plan.lower_bound, plan.optimal)
    )
