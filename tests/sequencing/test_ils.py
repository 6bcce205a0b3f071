"""Iterated local search: TSPLIB quality, determinism, scaling and missing legs."""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
import pytest
from tests.sequencing.instances import TSPLIB, TSPLIB_OPTIMA, random_problem, tsplib_problem

from weldpath.errors import NoPathError, ParameterError
from weldpath.sequencing import (
    ILSParams,
    SequenceProblem,
    SequenceResult,
    lower_bound,
    path_length,
    solve_sequence,
)
from weldpath.sequencing.tsplib import read_tour


@functools.cache
def _default_run(name: str) -> SequenceResult:
    """The default ILS on TSPLIB ``name`` with seed 0, solved once for the two tests of it
    below (the same call, deterministic under the seed), after a JIT warm-up (a compile must
    not eat into the search's wall-clock budget)."""
    solve_sequence(random_problem(12, 0), "ils", {"exact_below": 0, "kicks": 10})
    return solve_sequence(tsplib_problem(name), "ils", rng=0)


@pytest.mark.parametrize("name", sorted(TSPLIB_OPTIMA))
def test_tsplib_within_one_percent(name: str) -> None:
    p = tsplib_problem(name)
    opt = TSPLIB_OPTIMA[name]
    assert path_length(p.dist, read_tour(TSPLIB / f"{name}.opt.tour"), True) == opt
    res = _default_run(name)
    assert opt <= res.length <= 1.01 * opt
    assert res.stats["stopped_by"] in ("kicks", "stall")  # not the wall clock


@pytest.mark.parametrize("name", sorted(TSPLIB_OPTIMA))
def test_default_reaches_the_tsplib_optimum(name: str) -> None:
    """The default search finds the proven optimum of eil51, berlin52, st70."""
    res = _default_run(name)
    assert res.length == TSPLIB_OPTIMA[name]


def test_three_opt_and_lk_improve_a_descent_from_the_same_start() -> None:
    """Without kicks, each stronger move set ends at a shorter local optimum on st70."""
    p = tsplib_problem("st70")
    weak = solve_sequence(p, "ils", {"kicks": 0, "three_opt": False, "lk_depth": 0}, rng=0)
    three = solve_sequence(p, "ils", {"kicks": 0, "lk_depth": 0}, rng=0)
    assert three.length < weak.length
    assert three.length <= 1.06 * TSPLIB_OPTIMA["st70"]


@pytest.mark.parametrize("kick", ["segment-swap", "double-bridge", "segment-bridge"])
def test_deterministic_under_seed(kick: str) -> None:
    p = random_problem(120, 5)
    a = solve_sequence(p, "ils", {"kicks": 1000, "kick": kick}, rng=11)
    b = solve_sequence(p, "ils", {"kicks": 1000, "kick": kick}, rng=11)
    assert a.order == b.order and a.history == b.history and a.stats == b.stats
    assert int(a.stats["improving_kicks"]) > 0  # the kicks changed the tour: compared above
    c = solve_sequence(p, "ils", {"kicks": 1000, "kick": kick}, rng=12)
    assert sorted(c.order) == list(range(120))


def test_bad_parameters_are_rejected_by_name() -> None:
    bad_values: list[dict[str, Any]] = [
        {"kick": "bridge"},
        {"walk": 0},
        {"lk_depth": 51},
        {"engine": "lkh"},
        {"patience": -1},
        {"lk_width": 0},
        {"global_every": -1},
        {"restart_kicks": 0},
        {"restart_after": 0},
    ]
    for bad in bad_values:
        with pytest.raises(ParameterError, match=next(iter(bad))):
            ILSParams(**bad)


@pytest.mark.parametrize("engine", ["lk", "or-opt"])
@pytest.mark.parametrize(
    ("start", "closed"), [(None, False), (17, False), (None, True), (17, True)]
)
def test_route_shapes_close_to_bound(start: int | None, closed: bool, engine: str) -> None:
    """Every route shape within 2 % of the 1-tree bound on 300 nodes, on 1,000 kicks (they
    end within 1.7 %; within 1.4 % on 2,000 kicks, as on 5,000, which took 2.5 times as long;
    the bar was 4 % at 5,000)."""
    p = random_problem(300, 2, start=start, closed=closed)
    res = solve_sequence(p, "ils", {"kicks": 1_000, "engine": engine}, rng=0)
    if start is not None:
        assert res.order[0] == start
    assert res.length == pytest.approx(path_length(p.dist, res.order, closed))
    lb = lower_bound(p, iterations=200)
    assert lb.value <= res.length <= 1.02 * lb.value


def test_small_problems_go_to_exact_and_kernel_handles_them() -> None:
    p = random_problem(8, 4, closed=True)
    opt = solve_sequence(p, "exact").length
    solved_by = solve_sequence(p, "ils", rng=0).stats["solved_by"]
    assert isinstance(solved_by, str) and solved_by.startswith("exact")
    for n in (2, 3, 4, 6, 9):
        q = random_problem(n, n)
        res = solve_sequence(q, "ils", ILSParams(exact_below=0, kicks=500), rng=0)
        assert res.length >= solve_sequence(q, "exact").length - 1e-9
    res = solve_sequence(p, "ils", ILSParams(exact_below=0, kicks=2000), rng=0)
    assert res.length == pytest.approx(opt)


@pytest.mark.parametrize("engine", ["lk", "or-opt"])
def test_avoidable_missing_legs_are_avoided(engine: str) -> None:
    p0 = random_problem(60, 9, closed=True)
    d = np.array(p0.dist)
    rng = np.random.default_rng(0)
    nearest = np.argsort(d, axis=1)[:, 1]
    for i in rng.choice(60, 20, replace=False):  # cut many of the shortest legs
        d[i, nearest[i]] = d[nearest[i], i] = np.inf
    p = SequenceProblem(d, p0.ids, closed=True)
    # (2,000 kicks: the same tour as the default budget's 8,000, in a quarter of the time)
    res = solve_sequence(p, "ils", {"engine": engine, "kicks": 2000}, rng=0)
    assert res.stats["missing_legs"] == 0 and math.isfinite(res.length)


def test_unavoidable_missing_leg_is_reported() -> None:
    p0 = random_problem(30, 1, closed=True)
    d = np.array(p0.dist)
    d[0, 2:] = d[2:, 0] = np.inf  # node 0 has only one neighbour
    p = SequenceProblem(d, p0.ids, closed=True)
    res = solve_sequence(p, "ils", {"kicks": 2000}, rng=0, allow_missing=True)
    assert res.stats["missing_legs"] == 1 and res.length == math.inf
    with pytest.raises(NoPathError, match="found no order without"):
        solve_sequence(p, "ils", {"kicks": 2000}, rng=0)


def test_time_limit_stops_search() -> None:
    p = random_problem(400, 3)
    params = {"kicks": 10**9, "time_limit_s": 0.3, "chunk": 500, "patience": 0}
    res = solve_sequence(p, "ils", params, rng=0)
    assert res.stats["stopped_by"] == "time"  # the limit, not the kick budget, ended it


@pytest.mark.parametrize("band", [0.0, 0.5])
def test_or_opt_engine_is_deterministic_under_seed(band: float) -> None:
    p = random_problem(150, 6, start=3)
    params = {"kicks": 4000, "engine": "or-opt", "block": 20, "band": band}
    a = solve_sequence(p, "ils", params, rng=11)
    b = solve_sequence(p, "ils", params, rng=11)
    assert a.order == b.order and a.history == b.history and a.stats == b.stats
    assert a.order[0] == 3 and a.stats["engine"] == "or-opt"
    c = solve_sequence(p, "ils", params, rng=12)
    assert sorted(c.order) == list(range(150))


def test_or_opt_descent_ends_at_a_two_opt_and_or_opt_local_optimum() -> None:
    """No kicks: no improving 2-opt or 1-3 node Or-opt move over the candidate lists is left
    (Or-opt moves that pass the gain criterion: joining the segment's end ``a`` to the
    candidate ``c`` leaves a positive partial gain)."""
    p = random_problem(120, 8, closed=True)
    res = solve_sequence(p, "ils", {"kicks": 0, "engine": "or-opt"}, rng=0)
    d = np.asarray(p.dist)
    t = list(res.order)
    n = len(t)
    at = {v: i for i, v in enumerate(t)}
    nb = np.argsort(d + np.diag(np.full(n, np.inf)), axis=1)[:, :8]
    for a in range(n):
        for dr in (1, -1):
            b = t[(at[a] + dr) % n]
            for c in nb[a]:
                e = t[(at[c] + dr) % n]
                if c != b and e != a:
                    assert d[a, b] + d[c, e] - d[a, c] - d[b, e] <= 1e-9
            prev = t[(at[a] - dr) % n]
            for sl in (1, 2, 3):
                seg = [t[(at[a] + dr * s) % n] for s in range(sl)]
                nxt = t[(at[a] + dr * sl) % n]
                g0 = d[prev, a] + d[seg[-1], nxt] - d[prev, nxt]
                for c in nb[a]:
                    for c2 in (t[(at[c] + 1) % n], t[(at[c] - 1) % n]):
                        if c not in seg and c2 not in seg and g0 - d[a, c] > 1e-9:
                            assert g0 - d[a, c] + d[c, c2] - d[seg[-1], c2] <= 1e-9


def test_or_opt_engine_beats_its_own_descent() -> None:
    p = random_problem(200, 4, closed=True)
    descent = solve_sequence(p, "ils", {"kicks": 0, "engine": "or-opt"}, rng=0)
    ils = solve_sequence(p, "ils", {"kicks": 5000, "engine": "or-opt", "block": 30}, rng=0)
    assert ils.length < descent.length
    assert int(ils.stats["improving_kicks"]) > 0


def test_patience_stops_a_stalled_search_reproducibly() -> None:
    p = random_problem(60, 2, closed=True)
    params = {"kicks": 200_000, "patience": 1500, "chunk": 500}
    a = solve_sequence(p, "ils", params, rng=5)
    assert a.stats["stopped_by"] == "stall" and int(a.stats["kicks"]) < 200_000
    assert a.stats == solve_sequence(p, "ils", params, rng=5).stats
    full = solve_sequence(p, "ils", {**params, "kicks": 3000, "patience": 0}, rng=5)
    assert full.stats["stopped_by"] == "kicks" and full.stats["kicks"] == 3000


def test_walk_restarts_are_counted_reproducible_and_keep_the_best() -> None:
    p = random_problem(200, 7, closed=True)
    params = {"kicks": 1500, "patience": 0, "restart_after": 300, "chunk": 500}
    a = solve_sequence(p, "ils", params, rng=2)
    assert int(a.stats["restarts"]) > 0 and a.stats["stopped_by"] == "kicks"
    b = solve_sequence(p, "ils", params, rng=2)
    assert (a.order, a.stats) == (b.order, b.stats)
    assert list(a.history) == sorted(a.history, reverse=True)  # best so far
    assert a.length == pytest.approx(a.history[-1])  # the best tour is the one returned
    off = solve_sequence(p, "ils", {**params, "restart": False}, rng=2)
    assert off.stats["restarts"] == 0


def test_or_opt_engine_is_the_same_search_without_three_opt_moves() -> None:
    """``engine = "or-opt"`` (the former separate kernel's name) selects the 2-opt + Or-opt
    move set of the one kernel; the same kicks and seed give the same tour as the default
    engine with those moves switched off."""
    p = random_problem(150, 3, closed=True)
    kw: dict[str, Any] = {"kicks": 3000, "max_segment": 20}
    orr = solve_sequence(p, "ils", {**kw, "engine": "or-opt", "block": 20}, rng=4)
    assert orr.stats["three_opt"] is False and orr.stats["lk_depth"] == 0 and orr.stats["or_opt"]
    same = solve_sequence(p, "ils", {**kw, "three_opt": False}, rng=4)
    assert same.order == orr.order


@pytest.mark.parametrize(("start", "closed"), [(None, False), (3, False), (None, True), (3, True)])
def test_kernel_finds_the_held_karp_optimum_of_small_instances(
    start: int | None, closed: bool
) -> None:
    """Brute force: on 11-13 node instances (metric and not) of every route shape the kernel
    alone (no exact shortcut) ends on the Held-Karp optimum within 1,000 kicks (all 24 also
    within 500)."""
    for seed in range(3):
        for metric in (True, False):
            p = random_problem(11 + seed, seed, start=start, closed=closed, metric=metric)
            opt = solve_sequence(p, "exact").length
            res = solve_sequence(p, "ils", {"exact_below": 0, "kicks": 1000}, rng=seed)
            assert res.length == pytest.approx(opt, rel=1e-9, abs=1e-9), (seed, metric)
