"""The whole job, mesh + weld joints -> :class:`~weldpath.model.plan.Plan`: the stages, wired.

1. environment: the grid model, exact clearance checker and virtual joints (paper section 3);
2. route: the points legs join, home and start, :mod:`weldpath.pipeline.route`;
3. legs: the collision-free leg between pairs of points (section 4, eq. 2), :mod:`weldpath.legs`;
4. sequence: the visiting order over the leg matrix (section 5, eq. 1),
   :mod:`weldpath.pipeline.solver`;
5. bound: the optimum when an exact sequencer ran, else the 1-tree lower bound;
6. the plan: legs in visiting order, times and statistics, :mod:`weldpath.pipeline.assembly`;
   robot poses and cycle time, :mod:`weldpath.robot`; the objective,
   :mod:`weldpath.pipeline.objective`.

Without a workpiece (no mesh) every leg is the straight segment between the joints themselves:
pure sequencing of weld points.
"""

from __future__ import annotations

import dataclasses
import functools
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
from weldpath.environment import Environment, build_environment
from weldpath.errors import NoPathError, ParameterError
from weldpath.inputs import Joint, Workpiece, load_workpiece, read_joints
from weldpath.legs import LegJob, LegMatrix, first_legs
from weldpath.model.plan import REASON_APPROACH, REASON_NO_LEG, REASONS, Plan, Unreachable
from weldpath.pipeline.arm import ArmStage, adjust_gun_poses, arm_poses, make_arm, torch_reach
from weldpath.pipeline.arm_legs import arm_legs, legs_validity
from weldpath.pipeline.assembly import assemble, plan_times
from weldpath.pipeline.config import PlanParams
from weldpath.pipeline.gun import GunStage, gun_legs, gun_welds, weld_poses
from weldpath.pipeline.objective import make_solver, record_objective
from weldpath.pipeline.reachability import Reachability, check_start, drop_isolated
from weldpath.pipeline.route import HOME, Route
from weldpath.pipeline.route_stage import route_of
from weldpath.pipeline.solver import Solver, prove, proves_optimality, sequence
from weldpath.sequencing.base import SequenceProblem, SequenceResult
from weldpath.util.kernel_cache import prepare_kernel_cache

#: reasons found by the environment's snap (the others: approach move, no leg)
SNAP_REASONS = tuple(r for r in REASONS if r not in (REASON_APPROACH, REASON_NO_LEG))

log = logging.getLogger(__name__)

__all__ = ["HOME", "Route", "Solver", "Stages", "plan", "plan_job", "run_stages"]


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
    """Every intermediate result of one run (for the demo, experiments and debugging);
    ``problem`` and ``result`` are the last sequencing, in route lengths."""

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
    from weldpath.util import progress as bars

    with bars.shown(progress):
        prepare_kernel_cache()  # no stale kernels; the shipped ones where Numba looks
        return _run_stages(workpiece, joints, params, seed, executor, progress)


def _run_stages(
    workpiece: Workpiece | None,
    joints: Sequence[Joint],
    params: PlanParams | None,
    seed: int | None,
    executor: Executor | None,
    progress: bool,
) -> Stages:
    p = with_gun_margin(params or PlanParams())
    seed = p.seed if seed is None else int(seed)
    reach = Reachability(joints, p.skip_unreachable, p.start)
    t0 = time.perf_counter()
    env = None
    if workpiece is not None:  # (unreachable joints are gathered, not raised, by every stage)
        env = build_environment(workpiece, tuple(joints), p.environment, True, p.home)
    t_env = time.perf_counter() - t0
    route, lost, notes = route_of(env, joints, p.route)
    reach.add(lost, (*snap_note(env, lost), *notes))
    gun = None
    arm = make_arm(p.arm, p.gun.name) if p.arm.name is not None else None
    if env is not None and workpiece is not None and p.gun.name is not None:
        gun, route, (gun_lost, gun_notes) = gun_route(env, workpiece, route, p, arm)
        reach.add(gun_lost, gun_notes)
    elif arm is not None:
        route, arm_lost = arm_route(arm, joints, route, workpiece)
        reach.add(*arm_lost)
    if route.n == 0:
        reach.settle(0)
    exact = proves_optimality(p, len(route.ids))
    lazy = env is not None and p.legs.lazy(route.n, exact=exact)
    job = LegJob(env, p.local, p.local_params, seed, p.legs, executor, progress)
    near = functools.partial(route.initial_pairs, p.legs.neighbours) if lazy else None
    legs = first_legs(job, route.points, route.ids, near, exact)
    route, legs, isolated = drop_isolated(job, route, legs)
    reach.add(isolated)
    skipped = reach.settle(route.n)
    solve = make_solver(route, p, seed, lower_bounds=exact or legs.estimate is None, arm=arm)
    legs, problem, result = sequence(job, legs, solve, lazy)
    t_bound = time.perf_counter()
    legs, problem, result, bound, optimal = prove(job, legs, solve, problem, result, lazy)
    times = plan_times(t_env, legs, solve.time_s, time.perf_counter() - t_bound, t0)
    triangles = workpiece.triangles if workpiece is not None else None
    memo: dict[tuple[str, str, bytes], tuple[Any, str]] = {}

    def finish(
        legs: LegMatrix,
        problem: SequenceProblem,
        result: SequenceResult,
        bound: float,
        optimal: bool,
    ) -> Plan:
        """The plan of one order: assembled, the robot's poses, the gun along its legs."""
        order = route.joint_order(result, problem)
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
            skipped,
        )
        plan_ = robot.annotate(plan_, p.robot, {j.id: j.reference for j in joints}, triangles)
        if gun is not None:
            plan_ = gun_legs(weld_poses(plan_, gun), gun, env, p.robot, p.gun.repair, seed, memo)
        return plan_

    plan_ = finish(legs, problem, result, bound, optimal)
    if gun is not None:
        plan_, legs, problem, result = reroute_gun(
            plan_, route, job, legs, solve, lazy, p.gun.reroute_rounds, (problem, result), finish
        )
    if arm is not None:
        plan_ = arm_poses(plan_, arm)
        scene = legs_validity(arm, workpiece, gun)
        plan_ = arm_legs(plan_, arm, seed, scene, p.arm.legs, p.robot)
    plan_ = record_objective(plan_, p.objective, bound, optimal, arm=arm is not None)
    return Stages(plan_, env, route, legs, problem, result, solve)


def reroute_gun(
    plan_: Plan,
    route: Route,
    job: LegJob,
    legs: LegMatrix,
    solve: Solver,
    lazy: bool,
    rounds: int,
    last: tuple[SequenceProblem, SequenceResult],
    finish: Any,
) -> tuple[Plan, LegMatrix, SequenceProblem, SequenceResult]:
    """While legs of ``plan_`` are not proven clear for the gun: the order again without their
    pairs (``legs.avoid``; in lazy mode planning the new legs it uses), its bound, and the plan
    of it by ``finish(legs, problem, result, bound, optimal)``, at most ``rounds`` times. Keeps the
    plan with the fewest unproven legs, then the shortest; its gun record lists the avoided
    pairs. Stops early after a round that did not lower the number of unproven legs, and
    when no order avoids the pairs (:class:`NoPathError`)."""
    assert plan_.gun is not None
    at = {jid: i for i, jid in enumerate(route.ids)}
    best, (problem, result) = plan_, last
    done = 0
    while best.gun is not None and best.gun.unproven_legs and done < rounds:
        for k in plan_.gun.unproven_legs if plan_.gun is not None else ():
            a, b = at[plan_.legs[k].from_id], at[plan_.legs[k].to_id]
            legs.avoid.add((min(a, b), max(a, b)))
        done += 1
        try:
            legs, p2, r2 = sequence(job, legs, solve, lazy)
        except NoPathError as exc:
            log.info("gun: no order avoids the %d unproven pair(s): %s", len(legs.avoid), exc)
            break
        b2, o2 = solve.bound(legs, r2)
        bound = max(b2, best.lower_bound or 0.0)
        plan_ = finish(legs, p2, r2, bound, o2 or math.isclose(r2.length, bound, rel_tol=1e-9))
        assert plan_.gun is not None
        log.info(
            "gun reroute %d: %d legs not proven clear (was %d), route %.1f mm (was %.1f)",
            done,
            len(plan_.gun.unproven_legs),
            len(best.gun.unproven_legs),
            plan_.total_length,
            best.total_length,
        )
        fewer = len(plan_.gun.unproven_legs) < len(best.gun.unproven_legs)
        key = (len(plan_.gun.unproven_legs), plan_.total_length)
        if key < (len(best.gun.unproven_legs), best.total_length):
            best, problem, result = plan_, p2, r2
        if not fewer:  # (no progress: the same welds' legs fail again, as in a closed pocket)
            break
    if done and best.gun is not None:
        avoided = tuple(sorted((route.ids[a], route.ids[b]) for a, b in legs.avoid))
        gun_record = dataclasses.replace(best.gun, reroutes=done, avoided=avoided)
        best = dataclasses.replace(best, gun=gun_record)
    return best, legs, problem, result


def with_gun_margin(p: PlanParams) -> PlanParams:
    """With a gun, the grid reaches ``approach + gun_clearance`` beyond the part (plus two
    cells), so the gun's pre-positions lie inside it; recorded in the plan's parameters."""
    g = p.environment.grid
    if p.gun.name is None or g.bounds is not None:
        return p
    need = math.ceil((p.gun.access.approach + p.gun.access.gun_clearance) / g.cell) + 2
    if need <= g.margin_cells:
        return p
    grid = dataclasses.replace(g, margin_cells=need)
    return dataclasses.replace(p, environment=dataclasses.replace(p.environment, grid=grid))


def gun_route(
    env: Environment,
    workpiece: Workpiece,
    route: Route,
    p: PlanParams,
    arm: ArmStage | None = None,
) -> tuple[GunStage, Route, tuple[tuple[Unreachable, ...], tuple[str, ...]]]:
    """The gun stage on the route: the gun at every weld, the route's points moved to the
    gun's pre-positions, without the joints the gun (or the ``arm`` carrying it) cannot
    weld."""
    if p.approach is not None:
        raise ParameterError(
            "give --approach (the point torch's approach along the normal) or --gun (the "
            "gun's own straight approach, [gun] approach), not both"
        )
    n = route.n
    by_id = {j.id: j for j in env.joints}
    joints = [by_id[jid] for jid in route.ids[:n]]
    adjust = functools.partial(adjust_gun_poses, arm) if arm is not None else None
    stage, points, lost, notes = gun_welds(env, workpiece, joints, route.points[:n], p.gun, adjust)
    full = route.points.copy()
    full[:n] = points
    moved = dataclasses.replace(route, points=full, virtual=route.points[:n].copy())
    gone = {u.id for u in lost}
    if route.start is not None and route.ids[route.start] in gone:
        check_start(route.ids[route.start], lost)
    keep = [i for i, jid in enumerate(route.ids) if jid not in gone]
    return stage, moved.subset(keep), (lost, notes)


def arm_route(
    arm: ArmStage, joints: Sequence[Joint], route: Route, workpiece: Workpiece | None
) -> tuple[Route, tuple[tuple[Unreachable, ...], tuple[str, ...]]]:
    """The arm stage for the point torch: the route without the welds the arm cannot reach
    at any turn of the tool about its axis."""
    from weldpath.pipeline.arm import torch_normals

    n = route.n
    by_id = {j.id: j for j in joints}
    welds = [by_id[jid] for jid in route.ids[:n]]
    positions = np.array([j.position for j in welds], dtype=np.float64).reshape(-1, 3)
    triangles = workpiece.triangles if workpiece is not None else None
    virtual = route.virtual if route.virtual is not None else route.points[:n]
    normals = torch_normals(route.ids[:n], positions, [j.normal for j in welds], virtual, triangles)
    lost, notes = torch_reach(arm, route.ids[:n], positions, normals, workpiece)
    gone = {u.id for u in lost}
    if route.start is not None and route.ids[route.start] in gone:
        check_start(route.ids[route.start], lost)
    keep = [i for i, jid in enumerate(route.ids) if jid not in gone]
    return route.subset(keep), (lost, notes)


def snap_note(env: Environment | None, lost: Sequence[Unreachable]) -> tuple[str, ...]:
    """The note on joints without a virtual joint: how far the snap looked."""
    if env is None or not any(u.reason in SNAP_REASONS for u in lost):
        return ()
    snap, cell = env.params.max_snap, env.params.grid.cell
    return (f"(max_snap {snap} cells = {snap * cell:g} mm)",)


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
    :meth:`~weldpath.pipeline.config.PlanParams.from_options`. The plan records the joint
    file (with its sha256) and is verified by ``weldpath check``'s rules before it is returned
    (:class:`~weldpath.errors.PlanVerificationError` otherwise), as ``weldpath plan`` does.
    """
    from weldpath.outputs.writer import record_inputs, verify_plan

    base = PlanParams.from_toml(Path(config)).to_dict() if config is not None else None
    params = PlanParams.from_options(base, local=local, sequencer=sequencer, seed=seed, **options)
    work = load_workpiece(list(meshes)) if meshes else None
    from_file = isinstance(joints, str | os.PathLike)
    js = read_joints(joints) if isinstance(joints, str | os.PathLike) else list(joints)
    result = plan(work, js, params, executor=executor, progress=progress)
    result = record_inputs(result, Path(joints) if from_file else None)  # type: ignore[arg-type]
    verify_plan(result, work)  # as weldpath plan: a plan failing its own check is not returned
    return result
