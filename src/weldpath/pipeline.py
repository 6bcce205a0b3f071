"""The whole job, mesh + weld joints -> :class:`~weldpath.plan_data.Plan`, in the order data flows.

1. environment: the grid model, exact clearance checker and virtual joints (paper section 3);
2. legs: the collision-free leg between every pair of virtual joints (section 4, eq. 2);
3. sequence: the visiting order over the leg matrix (section 5, eq. 1), by a named sequencer;
4. bound: the optimum when an exact sequencer ran, else the 1-tree lower bound;
5. the plan: legs in visiting order, oriented along the route, with times and statistics.

Without a workpiece (no mesh) every leg is the straight segment between the joints themselves:
pure sequencing of weld points.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
import os
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from weldpath import robot
from weldpath.approach import apply_approach
from weldpath.config import PlanParams
from weldpath.environment import Environment, build_environment
from weldpath.environment.virtual import snap_joint
from weldpath.errors import JointError, NoPathError
from weldpath.inputs import Joint, Workpiece, load_workpiece, read_joints
from weldpath.legs import LegMatrix, coarse_estimates, nearest_pairs, plan_legs, refine_legs
from weldpath.legs.matrix import straight_matrix
from weldpath.plan_data import (
    Leg,
    MeshRef,
    Plan,
    PlanJoint,
    Unreachable,
    joints_digest,
    meshes_digest,
)
from weldpath.sequencing.base import (
    SequenceProblem,
    SequenceResult,
    missing_legs,
    strip_node,
    with_home,
)
from weldpath.unreachable import check_start, drop_isolated, in_joint_order

log = logging.getLogger(__name__)

HOME = "home"  #: id of the home position in legs and the leg matrix


def plan(
    workpiece: Workpiece | None,
    joints: Sequence[Joint],
    params: PlanParams | None = None,
    seed: int | None = None,
    executor: Executor | None = None,
    progress: bool = False,
) -> Plan:
    """Plan the collision-free weld route through ``joints`` around ``workpiece``.

    ``seed`` overrides ``params.seed``; ``executor`` runs the leg batches (default: a fork
    process pool); ``progress`` shows a progress bar on a terminal. Raises
    :class:`~weldpath.errors.NoPathError` naming the joint pairs when no order avoids the legs
    without a collision-free path, and :class:`~weldpath.errors.UnreachableJointsError` naming
    every joint without a virtual joint or without any collision-free leg, unless
    ``params.skip_unreachable`` (then the plan lists them in ``Plan.unreachable``).
    """
    return run_stages(workpiece, joints, params, seed, executor, progress).plan


@dataclass(frozen=True)
class Stages:
    """Every intermediate result of one run (for the demo, experiments and debugging)."""

    plan: Plan
    environment: Environment | None
    route: Route
    legs: LegMatrix
    problem: SequenceProblem
    result: SequenceResult
    solver: Solver


def run_stages(
    workpiece: Workpiece | None,
    joints: Sequence[Joint],
    params: PlanParams | None = None,
    seed: int | None = None,
    executor: Executor | None = None,
    progress: bool = False,
) -> Stages:
    """:func:`plan`, keeping the environment, leg matrix and sequencing problem."""
    from weldpath import progress as bars

    with bars.shown(progress):
        return _run_stages(workpiece, joints, params, seed, executor, progress)


def _run_stages(
    workpiece: Workpiece | None,
    joints: Sequence[Joint],
    params: PlanParams | None,
    seed: int | None,
    executor: Executor | None,
    progress: bool,
) -> Stages:
    p = params or PlanParams()
    seed = p.seed if seed is None else int(seed)
    t0 = time.perf_counter()
    env = (
        build_environment(workpiece, joints, p.environment, p.skip_unreachable, home=p.home)
        if workpiece is not None
        else None
    )
    t_env = time.perf_counter() - t0
    unreachable = env.unreachable if env is not None else ()
    check_start(p, unreachable)
    route = Route.of(env, env.joints if env is not None else joints, p)
    route, no_approach = apply_approach(env, env.joints if env is not None else joints, route, p)
    exact = proves_optimality(p, len(route.ids))
    lazy = env is not None and p.legs.lazy(route.n, exact=exact)
    legs = straight_matrix(route.points, route.ids)
    if lazy and env is not None and p.legs.estimates and not exact:
        t_est = time.perf_counter()
        legs.estimate = coarse_estimates(env, route.points)
        legs.stats["estimate_time_s"] = time.perf_counter() - t_est
    legs = plan_legs(
        env,
        route.points,
        route.ids,
        p.local,
        p.local_params,
        seed,
        p.legs,
        pairs=route.initial_pairs(p, legs) if lazy else None,
        base=legs,
        executor=executor,
        progress=progress,
        label="legs, round 1" if lazy else "legs",
    )
    route, legs, isolated = drop_isolated(env, route, legs, p, seed, executor, progress)
    unreachable = in_joint_order(joints, (*unreachable, *no_approach, *isolated))
    from weldpath.objective import make_solver, record_objective

    solve = make_solver(route, p, seed, lower_bounds=exact or legs.estimate is None)
    if lazy:
        legs = refine_legs(
            env,
            legs,
            solve.used_pairs,
            p.local,
            p.local_params,
            seed,
            p.legs,
            executor=executor,
            progress=progress,
        )
    # refine_legs stops after a round that planned nothing: its last solve is on these legs
    problem, result = solve.last if lazy and solve.last else solve(legs)
    check_reachable(problem, result, legs)
    order = route.joint_order(result, problem)
    t_bound = time.perf_counter()
    if lazy and not result.optimal:
        legs = tighten_bound(env, legs, solve, p, seed, executor, progress)
    bound, optimal = solve.bound(legs, result)
    times = {
        "environment": t_env,
        "estimates": float(legs.stats.get("estimate_time_s", 0.0)),
        "legs": float(legs.stats["time_s"]),
        "sequence": solve.time_s,
        "bound": time.perf_counter() - t_bound,
    }
    times["total"] = time.perf_counter() - t0
    plan_ = assemble(
        env,
        joints,
        route,
        legs,
        order,
        result,
        bound,
        optimal,
        p,
        seed,
        times,
        workpiece,
        unreachable,
    )
    plan_ = robot.annotate(
        plan_,
        p.robot,
        {j.id: j.reference for j in joints},
        workpiece.triangles if workpiece is not None else None,
    )
    plan_ = record_objective(plan_, p.objective, bound, optimal)
    return Stages(plan_, env, route, legs, problem, result, solve)


def plan_job(
    meshes: Sequence[str | os.PathLike[str]] | None = None,
    joints: str | os.PathLike[str] | Sequence[Joint] = (),
    *,
    local: str | None = None,
    sequencer: str | None = None,
    seed: int = 0,
    config: str | os.PathLike[str] | None = None,
    executor: Executor | None = None,
    progress: bool = False,
    **options: Any,
) -> Plan:
    """Convenience entry point (exported as ``weldpath.plan``): files in, plan out.

    ``meshes``: mesh files or ``None`` for straight legs; ``joints``: a joint file or a list of
    :class:`~weldpath.inputs.Joint`; ``config``: a TOML file applied first; ``options``: any
    parameter by its name (``start="3"``, ``closed=True``, ``home=(x, y, z)``, ``cell=5``,
    ``straight_first=False``, ``iterations=100``, ...), see
    :meth:`~weldpath.config.PlanParams.from_options`.
    """
    base = PlanParams.from_toml(config).to_dict() if config is not None else None
    params = PlanParams.from_options(base, local=local, sequencer=sequencer, seed=seed, **options)
    work = load_workpiece(list(meshes)) if meshes else None
    js = read_joints(joints) if isinstance(joints, str | os.PathLike) else list(joints)
    return plan(work, js, params, executor=executor, progress=progress)


@dataclass(frozen=True)
class Route:
    """The points legs are planned between: the virtual joints, then home if there is one."""

    ids: tuple[str, ...]  #: joint ids, then :data:`HOME`
    points: np.ndarray  #: (n [+1], 3) virtual joints (real joints without a mesh), then home
    n: int  #: number of joints
    start: int | None
    has_home: bool
    #: (n, 3) the virtual joints when ``points`` are approach points (weldpath.approach)
    virtual: np.ndarray | None = None

    @classmethod
    def of(cls, env: Environment | None, joints: Sequence[Joint], p: PlanParams) -> Route:
        ids = tuple(j.id for j in joints)
        pts = (
            env.virtual_positions()
            if env is not None
            else np.array([j.position for j in joints], dtype=np.float64).reshape(-1, 3)
        )
        start = None
        if p.start is not None:
            if p.start not in ids:
                raise JointError(
                    f"start joint {p.start!r} is not among the joints", joint_id=p.start
                )
            start = ids.index(p.start)
        if p.home is not None:
            home = np.asarray(p.home, dtype=np.float64)
            if env is not None:
                home = snap_joint(env.grid, Joint(HOME, home), env.params.max_snap).position
            pts = np.vstack([pts, home])
            ids = (*ids, HOME)
        return cls(ids, pts, len(joints), start, p.home is not None)

    def initial_pairs(self, p: PlanParams, legs: LegMatrix) -> list[tuple[int, int]]:
        """Lazy mode: each joint's nearest neighbours (by the collision-aware estimate when
        there is one, else by straight line) plus every home leg."""
        near = legs.estimate if legs.estimate is not None else legs.dist
        pairs = nearest_pairs(near[: self.n, : self.n], p.legs.neighbours)
        if self.has_home:
            pairs += [(i, self.n) for i in range(self.n)]
        return pairs

    def joint_order(self, result: SequenceResult, problem: SequenceProblem) -> tuple[int, ...]:
        """The joints (indices < n) in visiting order, home removed, from ``start`` on."""
        order = list(strip_node(result.order, self.n) if self.has_home else result.order)
        if self.start is not None and order[0] != self.start:
            if order[-1] == self.start:
                order.reverse()
            elif problem.closed and not self.has_home:
                k = order.index(self.start)
                order = order[k:] + order[:k]
            else:  # a heuristic left home for another joint: still honour the start
                log.warning(
                    "sequencer did not leave home for joint %s; moving it first",
                    self.ids[self.start],
                )
                order.remove(self.start)
                order.insert(0, self.start)
        return tuple(order)

    def subset(self, keep: Sequence[int]) -> Route:
        """The route through the points ``keep`` (increasing indices; home, if any, last)."""
        joints = [i for i in keep if i < self.n]
        start = joints.index(self.start) if self.start is not None else None
        return Route(
            tuple(self.ids[i] for i in keep),
            self.points[list(keep)].copy(),
            len(joints),
            start,
            self.has_home,
            None if self.virtual is None else self.virtual[joints].copy(),
        )

    def nodes(self, order: Sequence[int], closed: bool) -> list[int]:
        """Point indices the route passes, with home at both ends or the first joint again."""
        nodes = list(order)
        if self.has_home:
            return [self.n, *nodes, self.n]
        return [*nodes, nodes[0]] if closed else nodes


def proves_optimality(p: PlanParams, nodes: int) -> bool:
    """Will the chosen sequencer prove its order optimal on ``nodes`` nodes?"""
    from weldpath.sequencing.registry import SEQUENCERS

    if SEQUENCERS[p.sequencer].exact:
        return True
    return p.sequencer == "auto" and nodes <= getattr(p.sequencer_params, "max_exact", 0)


class Solver:
    """Builds the sequencing problem from a leg matrix and runs the chosen sequencer.

    With home and a fixed start, legs from home to every other joint cost ``C`` more (``C`` above
    any route), so the optimum leaves home for the start joint; ``C`` is taken off the bound.
    """

    def __init__(self, route: Route, p: PlanParams, seed: int, lower_bounds: bool = True) -> None:
        self.route, self.p, self.seed = route, p, seed
        self.lower_bounds = lower_bounds  #: sequence unplanned pairs on their lower bounds
        self.time_s = 0.0
        self.rounds = 0
        self.offset = 0.0
        self.last: tuple[SequenceProblem, SequenceResult] | None = None

    def problem(
        self, legs: LegMatrix, bounds: bool = False, settle: bool = False
    ) -> SequenceProblem:
        """The sequencing problem on ``legs``; ``bounds``: on the matrix of lower bounds
        (planned lengths, straight lines elsewhere) that plan bounds are computed on;
        ``settle``: on planned legs only (see ``LegParams.explore_rounds``)."""
        r, n = self.route, self.route.n
        d = legs.dist if bounds else legs.sequencing_matrix(self.lower_bounds, settle)
        if not r.has_home:
            return SequenceProblem(d, r.ids, start=r.start, closed=self.p.closed)
        base = SequenceProblem(d[:n, :n], r.ids[:n])
        h = np.array(d[n, :n], dtype=np.float64)
        if r.start is not None:  # (from the larger matrix, so it is the same for both)
            big = legs.sequencing_matrix(self.lower_bounds)
            finite = big[np.isfinite(big)]
            self.offset = (n + 2) * float(finite.max(initial=1.0)) + 1.0
            h = h + self.offset
            h[r.start] -= self.offset
        return with_home(base, h, home_id=HOME)

    def __call__(self, legs: LegMatrix) -> tuple[SequenceProblem, SequenceResult]:
        """Sequence on ``legs``; from the second call on, starting from the last order."""
        from weldpath.sequencing.registry import solve_sequence

        settle = not self.lower_bounds and self.rounds >= self.p.legs.explore_rounds
        t0 = time.perf_counter()
        for planned_only in (True, False) if settle else (False,):
            problem = self.problem(legs, settle=planned_only)
            if self.last is not None and self.last[0].n == problem.n:
                problem = dataclasses.replace(problem, initial=tuple(self.last[1].order))
            result = solve_sequence(
                problem,
                self.p.sequencer,
                self.p.sequencer_params,
                np.random.default_rng(self.seed),
                allow_missing=True,
            )
            if not result.stats.get("missing_legs"):  # (settling failed: explore once more)
                break
        self.time_s += time.perf_counter() - t0
        self.rounds += 1
        self.last = (problem, result)
        return problem, result

    def used_pairs(self, legs: LegMatrix) -> list[tuple[int, int]]:
        """Lazy mode: the point pairs of the order found on ``legs``."""
        problem, result = self(legs)
        nodes = list(result.order)
        if problem.closed:
            nodes.append(nodes[0])
        return list(itertools.pairwise(nodes))

    def bound(self, legs: LegMatrix, result: SequenceResult) -> tuple[float, bool]:
        """(lower bound, proven optimal) of the route over ``legs``: the optimum when the
        sequencer proved it on the matrix of lower bounds, else the 1-tree bound of that matrix
        (exact DP for small problems, which may prove it too). Estimates and capped legs never
        enter it: unplanned and capped pairs count at their straight-line length."""
        same = self.lower_bounds and not legs.capped
        if same and result.optimal and math.isfinite(result.length):
            return result.length - self.offset, True
        from weldpath.sequencing.bound import lower_bound

        length = result.length - self.offset
        lb = lower_bound(self._bound_problem(legs))
        proven = lb.optimal and math.isclose(lb.value, length, rel_tol=1e-9)
        return max(float(lb.value), 0.0), proven

    def bound_pairs(self, legs: LegMatrix, iterations: int = 100) -> list[tuple[int, int]]:
        """The unplanned pairs (``i < j``) that the 1-tree bound on ``legs`` rests on: their
        straight-line lengths are what keeps the bound low (``LegParams.bound_rounds``)."""
        from weldpath.sequencing.bound import lower_bound

        if legs.n <= 12:  # the bound is the exact DP there: no tree to tighten
            return []
        lb = lower_bound(self._bound_problem(legs), method="1-tree", iterations=iterations)
        return legs.unplanned((int(a), int(b)) for a, b in lb.edges)

    def _bound_problem(self, legs: LegMatrix) -> SequenceProblem:
        """The problem the bound is computed on: the matrix of lower bounds; with home and a
        start, the home tour without the start (a relaxation, since ``offset`` is not a
        length)."""
        problem = self.problem(legs, bounds=True)
        if self.offset:
            n = self.route.n
            h = problem.dist[n, :n] - self.offset
            h[self.route.start] += self.offset
            problem = with_home(
                SequenceProblem(problem.dist[:n, :n], problem.ids[:n]), h, home_id=HOME
            )
        return problem


def tighten_bound(
    env: Environment | None,
    legs: LegMatrix,
    solve: Solver,
    p: PlanParams,
    seed: int,
    executor: Executor | None,
    progress: bool,
) -> LegMatrix:
    """Plan the unplanned legs the 1-tree bound rests on, ``p.legs.bound_rounds`` times.

    In lazy mode an unplanned pair counts at its straight-line length; on a car body the
    cheapest such pairs are welds on the two sides of a sheet, metres apart for the torch, and
    the 1-tree takes exactly those. Planning them raises the bound to what the legs really
    cost; it stays a bound, since a planned length is never below the straight line.
    """
    for k in range(p.legs.bound_rounds):
        pairs = solve.bound_pairs(legs)
        if not pairs:
            break
        log.info("bound round %d: the bound rests on %d unplanned legs", k + 1, len(pairs))
        legs = plan_legs(
            env,
            legs.points,
            legs.ids,
            p.local,
            p.local_params,
            seed,
            p.legs,
            pairs=pairs,
            base=legs,
            executor=executor,
            progress=progress,
            label=f"legs for the bound, round {k + 1}",
        )
    return legs


def check_reachable(problem: SequenceProblem, result: SequenceResult, legs: LegMatrix) -> None:
    """Raise :class:`NoPathError` if the order needs a leg without a collision-free path."""
    used = missing_legs(problem, result.order)
    if not used:
        return
    pairs = legs.missing_pairs()
    listed = ", ".join(f"{a}-{b}" for a, b in pairs[:20]) + (" ..." if len(pairs) > 20 else "")
    capped = (
        f" ({len(legs.capped)} of them because the planner's search budget ran out: "
        "raise its max_expansions)"
        if legs.capped
        else ""
    )
    raise NoPathError(
        f"no collision-free path for {len(pairs)} joint pair(s) ({listed}){capped} and no weld "
        f"order avoids them (the best order still needs "
        f"{', '.join(f'{a}-{b}' for a, b in used)}); "
        "check those joints, lower the clearance or use a finer cell",
        pairs=pairs,
    )


def assemble(
    env: Environment | None,
    joints: Sequence[Joint],
    route: Route,
    legs: LegMatrix,
    order: Sequence[int],
    result: SequenceResult,
    bound: float,
    optimal: bool,
    p: PlanParams,
    seed: int,
    times: dict[str, float],
    workpiece: Workpiece | None,
    unreachable: Sequence[Unreachable] = (),
) -> Plan:
    """The :class:`Plan`: legs along the route, totals, provenance and statistics.

    ``joints`` are all the job's joints; those in ``unreachable`` get no virtual joint."""
    nodes = route.nodes(order, p.closed)
    plan_legs_: list[Leg] = []
    for a, b in itertools.pairwise(nodes):
        wp = legs.path(a, b)
        source = "straight" if legs.source(a, b) == "straight" else p.local
        clear = env.checker.polyline_clearance(wp) if env is not None else None
        plan_legs_.append(
            Leg(route.ids[a], route.ids[b], float(legs.dist[a, b]), wp, source, clear)
        )
    at = {jid: i for i, jid in enumerate(route.ids[: route.n])}
    virtual = route.points if route.virtual is None else route.virtual
    pj = tuple(
        PlanJoint(
            j.id,
            np.asarray(j.position, dtype=np.float64),
            virtual[at[j.id]].copy() if j.id in at else None,
            j.normal,
            route.points[at[j.id]].copy() if j.id in at and route.virtual is not None else None,
        )
        for j in joints
    )
    meshes = (
        tuple(MeshRef(_mesh_path(s.path), s.sha256) for s in workpiece.sources)
        if workpiece is not None
        else ()
    )
    total = float(sum(leg.length for leg in plan_legs_))
    gap = (total - bound) / bound if bound is not None and bound > 0 else None
    return Plan(
        joints=pj,
        sequence=tuple(route.ids[i] for i in order),
        closed=bool(p.closed),
        legs=tuple(plan_legs_),
        total_length=total,
        lower_bound=bound,
        optimal=optimal,
        parameters=plan_parameters(p, seed, env, plan_legs_),
        meshes=meshes,
        home=route.points[route.n].copy() if route.has_home else None,
        times=times,
        statistics=statistics(env, legs, result),
        unreachable=tuple(unreachable),
        joints_sha256=joints_digest(pj),
        workpiece_sha256=meshes_digest(meshes),
        stated_gap=gap,
    )


def plan_parameters(
    p: PlanParams, seed: int, env: Environment | None, legs: Sequence[Leg]
) -> dict[str, Any]:
    """The plan file's ``parameters``: the headline values plus the full config to repeat it."""
    config = p.to_dict()
    config["plan"]["seed"] = seed
    g = p.environment.grid
    return {
        "cell": g.cell,
        "clearance": g.clearance if env is not None else 0.0,
        "rule": g.rule,
        "local": p.local,
        "planners": sorted({leg.planner for leg in legs}),
        "sequencer": p.sequencer,
        "seed": seed,
        "straight_first": p.legs.straight_first,
        "approach": p.approach,
        "objective": p.objective,
        "config": config,
    }


def statistics(env: Environment | None, legs: LegMatrix, result: SequenceResult) -> dict[str, Any]:
    """Solver statistics for the plan file: legs, sequencer (with its history), grid."""
    out: dict[str, Any] = {
        "legs": dict(legs.stats),
        "leg_rounds": list(legs.rounds),
        "sequencer": {
            "name": result.sequencer,
            "iterations": result.iterations,
            "time_s": result.time_s,
            "optimal": result.optimal,
            "length": result.length,
            "history": list(result.history),
            "stats": dict(result.stats),
        },
    }
    if env is not None:
        g = env.grid
        coarse = env.coarse
        out["coarse"] = (
            {
                "block": coarse.block,
                "regions": coarse.n_regions,
                "edges": len(coarse.indices) // 2,
                "time_s": coarse.time_s,
                "bytes": coarse.nbytes,
            }
            if coarse is not None
            else None
        )
        out["environment"] = {
            "shape": list(g.shape),
            "cells": g.n_cells,
            "obstacle_cells": g.obstacle_cells,
            "time_s": env.time_s,
            "warnings": list(env.warnings),
            "virtual_offsets": {v.id: v.offset for v in env.virtual},
        }
    return out


def _mesh_path(path: Path) -> str:
    """Absolute path of a mesh file (the plan file stores it relative to itself); names of
    in-memory workpieces are kept as they are."""
    return os.path.abspath(path) if Path(path).is_file() else str(path)
