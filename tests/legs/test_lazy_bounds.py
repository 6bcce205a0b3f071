"""Lazy leg planning keeps its promises: a capped or unplanned leg never makes a plan look
better than it is, and estimates guide but never bound (that workers do not change the plan is
tests/pipeline/test_pipeline.py::test_result_does_not_depend_on_workers_or_executor)."""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from tests.pipeline.scenes import ClampScene, quick_legs, write_clamp_scene

from weldpath.environment.relaxed import RelaxedSpace
from weldpath.errors import ParameterError
from weldpath.legs import LegMatrix, plan_legs
from weldpath.legs.lazy import ellipse_bound, relaxed_space, zone_stops
from weldpath.legs.matrix import straight_matrix
from weldpath.legs.planning import LegJob
from weldpath.pipeline import run_stages
from weldpath.pipeline.config import PlanParams
from weldpath.sequencing.base import SequenceProblem
from weldpath.sequencing.registry import solve_sequence

#: Eight joints on the plate round the clamp (x = 0, |y| < 30): legs across it are detours.
XY = ((-30, 0), (30, 0), (-30, 20), (30, -20), (20, 40), (-20, -40), (-12, 20), (12, 20))


@pytest.fixture
def scene(tmp_path: Path) -> ClampScene:
    return write_clamp_scene(tmp_path / "scene", XY)


def true_optimum(scene: ClampScene, p: PlanParams) -> float:
    """The optimal open route over every leg planned without a search budget (exact DP)."""
    full = dataclasses.replace(p, local_params=None, legs=quick_legs(mode="all"))
    st = run_stages(scene.workpiece, scene.joints, full)
    legs = plan_legs(
        st.environment, st.route.points, st.route.ids, full.local, full.local_params, 0, full.legs
    )
    assert np.isfinite(legs.dist).all()
    res = solve_sequence(SequenceProblem(legs.dist, legs.ids), "exact")
    return float(res.length)


@pytest.mark.parametrize("sequencer", ["ils", "exact"])
@pytest.mark.parametrize("mode", ["all", "neighbours"])
def test_capped_legs_never_raise_the_bound_above_the_optimum(
    scene: ClampScene, sequencer: str, mode: str
) -> None:
    capped = PlanParams.from_options(
        None, local="lazy-theta", sequencer=sequencer, max_expansions=40
    )
    capped = dataclasses.replace(capped, legs=quick_legs(mode=mode, neighbours=2))
    st = run_stages(scene.workpiece, scene.joints, capped)
    assert st.legs.capped, "the budget must cap some detour legs for this test to mean anything"
    p = st.plan
    best = true_optimum(scene, capped)
    assert p.lower_bound is not None
    assert p.lower_bound <= best + 1e-9
    assert p.total_length >= best - 1e-9  # the plan's route is a real route
    assert not p.optimal or np.isclose(p.total_length, best)
    # no plan leg is a capped one
    capped_ids = {frozenset((st.legs.ids[a], st.legs.ids[b])) for a, b in st.legs.capped}
    assert not capped_ids & {frozenset((leg.from_id, leg.to_id)) for leg in p.legs}


@pytest.mark.parametrize(("relaxed", "escape"), [(0, False), (8, False), (0, True)])
def test_estimates_guide_but_the_bound_uses_lower_bounds(
    scene: ClampScene, relaxed: int, escape: bool
) -> None:
    """Unplanned pairs enter the bound at the straight line, or raised to the relaxed grid's
    lower bounds (``bound_relaxed``, ``bound_escape``), never at the estimate."""
    legs_p = quick_legs(
        mode="neighbours",
        neighbours=1,
        bound_rounds=0,
        bound_relaxed=relaxed,
        bound_escape=escape,
    )
    p = dataclasses.replace(PlanParams(sequencer="ils"), legs=legs_p)
    st = run_stages(scene.workpiece, scene.joints, p)
    legs = st.legs
    assert legs.estimate is not None
    straight = np.linalg.norm(legs.points[:, None] - legs.points[None], axis=-1)
    assert (legs.estimate >= straight - 1e-9).all()
    unplanned = ~legs.exact
    if relaxed or escape:
        assert (legs.dist[unplanned] >= straight[unplanned] - 1e-9).all()
    else:
        assert np.allclose(legs.dist[unplanned], straight[unplanned])
    assert st.plan.lower_bound is not None
    assert st.plan.lower_bound <= true_optimum(scene, p) + 1e-9


@pytest.fixture(scope="module")
def all_legs(
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[LegMatrix, RelaxedSpace, list, LegJob]:
    """Every leg of the clamp scene planned, its relaxed space, the joints' zone stops and the
    job: what the bounds below are compared with (planned once for all of them)."""
    scene = write_clamp_scene(tmp_path_factory.mktemp("bounds") / "scene", XY)
    p = dataclasses.replace(PlanParams(sequencer="ils"), legs=quick_legs(mode="all"))
    st = run_stages(scene.workpiece, scene.joints, p)
    job = LegJob(st.environment, p.local, p.local_params, 0, p.legs, None, False)
    space = relaxed_space(job)
    assert space is not None
    return st.legs, space, zone_stops(job, st.legs), job


def test_relaxed_bounds_stay_below_the_planned_legs(
    all_legs: tuple[LegMatrix, RelaxedSpace, list, LegJob],
) -> None:
    """The relaxed bound of every pair (approach zones included) stays at or below the leg the
    planner finds for it, a real collision-free leg, so at least the shortest one."""
    legs, space, stops, _ = all_legs
    for i in range(legs.n):
        for j in range(i + 1, legs.n):
            res = space.query(legs.points[i], legs.points[j], 1e4, stops[i], stops[j])
            assert res.reached or res.expansions == 0
            assert res.bound <= legs.dist[i, j] + 1e-9


def test_escape_bounds_stay_below_the_planned_legs(
    all_legs: tuple[LegMatrix, RelaxedSpace, list, LegJob],
) -> None:
    """One escape flood from each joint bounds every other joint's leg (approach zones
    included): never above the leg the planner finds (how far above the straight line it gets
    round a sheet is tests/environment/test_relaxed.py's)."""
    legs, space, stops, _ = all_legs
    for i in range(legs.n):
        others = [j for j in range(legs.n) if j != i]
        res = space.escape(
            legs.points[i], stops[i], legs.points[others], [stops[j] for j in others], 500.0
        )
        straight = np.linalg.norm(legs.points[others] - legs.points[i], axis=1)
        assert (res.bound >= straight - 1e-9).all()
        assert (res.bound <= legs.dist[i, others] + 1e-9).all()


def test_ellipse_bounds_stay_below_the_planned_legs(
    all_legs: tuple[LegMatrix, RelaxedSpace, list, LegJob],
) -> None:
    """The ellipse flood of every pair (approach zones included) settles at or below the leg
    the planner finds for it, and some pairs get more than their straight line."""
    legs, space, stops, _ = all_legs
    above = 0
    for i in range(legs.n):
        for j in range(i + 1, legs.n):
            cap = legs.dist[i, j] + 50.0
            res = space.ellipse(legs.points[i], stops[i], legs.points[j], stops[j], cap)
            straight = float(np.linalg.norm(legs.points[i] - legs.points[j]))
            assert straight - 1e-9 <= res.bound <= legs.dist[i, j] + 1e-9
            above += res.bound > straight + 1.0
    assert above > 0


def test_ellipse_rounds_raise_pairs_to_proven_bounds(
    all_legs: tuple[LegMatrix, RelaxedSpace, list, LegJob],
) -> None:
    """The ellipse stage on a matrix with nothing planned (estimates: the planned lengths)
    raises pairs the needs name, never above the leg the planner finds, and floods no pair
    again once its flood settled (here all settle in the first round)."""
    planned, _, _, job = all_legs
    legs = straight_matrix(planned.points, planned.ids)
    legs.estimate = planned.dist.copy()
    pairs = [(i, j) for i in range(legs.n) for j in range(i + 1, legs.n)][:12]
    job = dataclasses.replace(job, params=dataclasses.replace(job.params, bound_ellipse=2))
    out = ellipse_bound(job, legs, lambda m: dict.fromkeys(pairs, math.nan))
    assert (out.dist <= planned.dist + 1e-9).all()
    assert out.stats.ellipse_rounds == 1
    assert out.stats.ellipse_floods and 0 < out.stats.ellipse_floods <= len(pairs)
    assert out.stats.ellipse_raised and out.stats.ellipse_raised > 0
    assert not np.triu(out.exact, 1).any()  # (no leg planned)


def test_ellipse_state_carries_over_between_calls(
    all_legs: tuple[LegMatrix, RelaxedSpace, list, LegJob],
) -> None:
    """A second call with the first call's state floods none of the pairs the first settled,
    and what it writes is the same proven bounds; without the state it floods them again."""
    from weldpath.legs.lazy import EllipseState

    planned, _, _, job = all_legs
    pairs = [(i, j) for i in range(planned.n) for j in range(i + 1, planned.n)][:12]
    needs = lambda m: dict.fromkeys(pairs, math.nan)  # noqa: E731
    job = dataclasses.replace(job, params=dataclasses.replace(job.params, bound_ellipse=1))

    def fresh() -> LegMatrix:
        legs = straight_matrix(planned.points, planned.ids)
        legs.estimate = planned.dist.copy()
        return legs

    state = EllipseState()
    once = ellipse_bound(job, fresh(), needs, state=state)
    first = once.stats.ellipse_floods
    assert first and state.final and state.target
    again = ellipse_bound(job, once, needs, rounds=1, state=state)
    assert again.stats.ellipse_floods == first  # (stats add up: nothing flooded again)
    blind = ellipse_bound(job, fresh(), needs)
    np.testing.assert_array_equal(blind.dist, once.dist)
    assert (again.dist <= planned.dist + 1e-9).all()


def test_bound_rounds_flood_between_rounds(
    all_legs: tuple[LegMatrix, RelaxedSpace, list, LegJob], monkeypatch: pytest.MonkeyPatch
) -> None:
    """tighten_bound floods ``ELLIPSE_BETWEEN`` ellipse rounds before every bound round after
    the first (on one state), and every pair stays at or below the leg the planner finds."""
    import weldpath.legs.lazy as lazy

    planned, _, _, job = all_legs
    legs = straight_matrix(planned.points, planned.ids)
    legs.estimate = planned.dist.copy()
    pairs = [(i, j) for i in range(planned.n) for j in range(i + 1, planned.n)][:6]
    calls: list[tuple[int | None, int]] = []
    real = lazy.ellipse_bound

    def spy(
        j: LegJob,
        m: LegMatrix,
        needs: Callable[[LegMatrix], dict[tuple[int, int], float]],
        space: RelaxedSpace | None = None,
        rounds: int | None = None,
        state: lazy.EllipseState | None = None,
    ) -> LegMatrix:
        calls.append((rounds, id(state)))
        return real(j, m, needs, space, rounds, state)

    monkeypatch.setattr(lazy, "ellipse_bound", spy)
    job = dataclasses.replace(job, params=dataclasses.replace(job.params, bound_rounds=3))
    out = lazy.tighten_bound(
        job, legs, lambda m: m.unplanned(pairs), lambda m: dict.fromkeys(m.unplanned(pairs), 1.0)
    )
    assert [r for r, _ in calls] == [None, lazy.ELLIPSE_BETWEEN, lazy.ELLIPSE_BETWEEN][: len(calls)]
    assert len(calls) >= 2 and len({s for _, s in calls}) == 1
    assert (out.dist <= planned.dist + 1e-6).all()


def test_escape_pairs_cover_every_detour_candidate() -> None:
    """The greedy choice of floods covers every candidate pair once, from one of its ends."""
    from weldpath.legs.lazy import ESCAPE_PARTNERS, ESCAPE_WORTH, escape_pairs
    from weldpath.legs.matrix import straight_matrix

    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 100, (30, 3))
    legs = straight_matrix(pts, [str(k) for k in range(30)])
    est = legs.dist * rng.choice([1.0, 4.0], size=legs.dist.shape)
    legs.estimate = np.maximum(est, est.T)
    plan = escape_pairs(legs)
    covered = {(min(s, j), max(s, j)) for s, todo in plan.items() for j in todo}
    worth = (legs.estimate >= ESCAPE_WORTH * legs.dist) & ~np.eye(30, dtype=bool)
    for i in range(30):
        cand = np.flatnonzero(worth[i])
        near = cand[np.argsort(legs.dist[i, cand], kind="stable")][:ESCAPE_PARTNERS]
        for j in near:
            assert (min(i, int(j)), max(i, int(j))) in covered
    assert len(covered) == sum(len(t) for t in plan.values())  # each pair once


def test_neighbours_are_chosen_by_the_collision_aware_estimate(scene: ClampScene) -> None:
    """Joints 1 (-30, 0) and 7 (-12, 20) sit on one side of the clamp, 8 (12, 20) on the
    other, closer to 7 as the crow flies than 1 is: the estimate (coarse blocks of 2 cells)
    ranks 1 first."""
    base = PlanParams(sequencer="ils")
    env = dataclasses.replace(base.environment, coarse_block=2)
    p = dataclasses.replace(base, environment=env, legs=quick_legs(mode="neighbours"))
    st = run_stages(scene.workpiece, scene.joints, p)
    i7, i1, i8 = (st.route.ids.index(k) for k in ("7", "1", "8"))
    straight = np.linalg.norm(st.legs.points[i7] - st.legs.points, axis=1)
    assert straight[i8] < straight[i1]
    assert st.legs.estimate is not None
    assert st.legs.estimate[i7, i1] < st.legs.estimate[i7, i8]
    pairs = st.route.initial_pairs(p.legs.neighbours, st.legs)
    assert (min(i7, i1), max(i7, i1)) in pairs


@pytest.mark.parametrize("objective", ["length", "time"])
def test_settling_rounds_use_planned_legs_only(scene: ClampScene, objective: str) -> None:
    """With explore_rounds = 1 the second sequencing may use planned legs only: the lazy
    loop then settles at once, and the result is still a valid route and bound."""
    p = PlanParams.from_options(None, sequencer="ils", objective=objective)
    p = dataclasses.replace(p, legs=quick_legs(mode="neighbours", neighbours=1, explore_rounds=1))
    st = run_stages(scene.workpiece, scene.joints, p)
    assert st.legs.stats.lazy_rounds is not None and st.legs.stats.lazy_rounds <= 2
    used = list(zip(st.plan.sequence, st.plan.sequence[1:]))
    ids = st.legs.ids
    assert all(st.legs.exact[ids.index(a), ids.index(b)] for a, b in used)
    obj = st.plan.objective
    assert obj is not None and obj.lower_bound is not None
    assert obj.lower_bound <= obj.total + 1e-9


def test_bound_relaxed_must_not_be_negative() -> None:
    with pytest.raises(ParameterError, match="bound_relaxed"):
        quick_legs(bound_relaxed=-1)
    with pytest.raises(ParameterError, match="escape_radius"):
        quick_legs(escape_radius=0.0)
    with pytest.raises(ParameterError, match="bound_ellipse"):
        quick_legs(bound_ellipse=-1)


def test_the_bound_legs_can_only_shorten_the_route(scene: ClampScene) -> None:
    """The legs planned for the bound are real legs: the route is sought again with them and
    kept only when shorter, so it is never longer than without bound rounds, and it uses
    planned legs only."""
    runs = {}
    for rounds in (0, 2):
        legs_p = quick_legs(mode="neighbours", neighbours=1, bound_rounds=rounds)
        p = dataclasses.replace(PlanParams(sequencer="ils"), legs=legs_p)
        runs[rounds] = run_stages(scene.workpiece, scene.joints, p)
    without, with_ = runs[0].plan, runs[2].plan
    assert with_.total_length <= without.total_length + 1e-9
    legs = runs[2].legs
    ids = legs.ids
    assert all(
        legs.exact[ids.index(a), ids.index(b)] for a, b in itertools.pairwise(with_.sequence)
    )
    assert with_.lower_bound is not None and with_.lower_bound <= with_.total_length + 1e-9


def test_the_floods_give_the_same_bounds_on_one_thread_and_on_two(
    all_legs: tuple[LegMatrix, RelaxedSpace, list, LegJob],
) -> None:
    """The escape and ellipse stages flood on the job's workers as threads, each with its own
    memo; the bounds they write are the same as on one thread (from a fresh space each)."""
    import threading

    from weldpath.legs.lazy import escape_bound, flood_threads

    planned, _, _, job = all_legs
    pairs = [(a, b) for a in range(planned.n) for b in range(a + 1, planned.n)][:16]
    out = []
    for workers in (1, 2):
        j = dataclasses.replace(job, params=dataclasses.replace(job.params, workers=workers))
        legs = straight_matrix(planned.points, planned.ids)
        legs.estimate = planned.dist.copy()
        space = relaxed_space(j)
        assert space is not None
        seen: set[str] = set()
        real = space.ellipse

        def ellipse(*a: object, real: object = real, seen: set[str] = seen) -> object:
            seen.add(threading.current_thread().name)
            return real(*a)  # type: ignore[operator]

        space.ellipse = ellipse  # type: ignore[method-assign, assignment]
        legs = escape_bound(j, legs, space)
        legs = ellipse_bound(j, legs, lambda m: dict.fromkeys(pairs, math.nan), space)
        space.close()
        assert legs.stats.escape_floods and legs.stats.ellipse_floods
        assert legs.stats.ellipse_floods > 1
        out.append((legs.dist.copy(), legs.stats.escape_raised, legs.stats.ellipse_raised))
        if flood_threads(j) > 1:
            assert len(seen) == 2 and all(s.startswith("weldpath-flood") for s in seen)
    np.testing.assert_array_equal(out[0][0], out[1][0])
    assert out[0][1:] == out[1][1:]
    assert (out[0][0] <= planned.dist + 1e-9).all()
