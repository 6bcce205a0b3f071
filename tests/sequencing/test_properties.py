"""Contract properties every registered sequencer must satisfy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tests.sequencing.instances import random_problem

from weldpath.sequencing import (
    SEQUENCERS,
    ILSParams,
    SequenceProblem,
    Sequencer,
    SequenceResult,
    make_params,
    path_length,
    solve_sequence,
)

VARIANTS = [(name, None) for name in SEQUENCERS] + [
    ("ils", ILSParams(exact_below=0, kicks=300)),
    ("ils", ILSParams(exact_below=0, kicks=300, kick="segment-swap", lk_depth=0)),
    ("ils", ILSParams(exact_below=0, kicks=300, kick="segment-bridge", three_opt=False)),
    ("ils", ILSParams(exact_below=0, kicks=300, kick="double-bridge", walk=3, lk_depth=12)),
    ("ils", ILSParams(exact_below=0, kicks=300, engine="or-opt")),
    ("ils", ILSParams(exact_below=0, kicks=300, engine="or-opt", block=2, band=0.5)),
]


@st.composite
def problems(draw: st.DrawFn) -> SequenceProblem:
    """Tiny random symmetric instances (metric or not) of every route shape."""
    n = draw(st.integers(2, 7))
    vals = draw(st.lists(st.floats(0, 100, allow_nan=False), min_size=n * n, max_size=n * n))
    a = np.triu(np.array(vals).reshape(n, n), 1)
    start = draw(st.one_of(st.none(), st.integers(0, n - 1)))
    return SequenceProblem(
        a + a.T, tuple(f"j{i}" for i in range(n)), start=start, closed=draw(st.booleans())
    )


def test_registry_contents_and_flags() -> None:
    assert {"pso", "exact", "ils", "fast-tsp", "auto"} <= set(SEQUENCERS)
    for name, seq in SEQUENCERS.items():
        assert isinstance(seq, Sequencer)
        assert seq.name == name
        assert isinstance(make_params(name), seq.params_type)
    assert SEQUENCERS["exact"].exact and not SEQUENCERS["exact"].stochastic
    assert SEQUENCERS["pso"].stochastic and SEQUENCERS["pso"].deterministic
    assert not SEQUENCERS["fast-tsp"].deterministic


@settings(max_examples=40, deadline=None)
@given(problems(), st.integers(0, 2**32 - 1))
def test_every_sequencer_honours_the_contract(p: SequenceProblem, seed: int) -> None:
    opt = solve_sequence(p, "exact").length
    for name, params in VARIANTS:
        res = SEQUENCERS[name](p, params, np.random.default_rng(seed))
        assert isinstance(res, SequenceResult)
        assert sorted(res.order) == list(range(p.n)), name
        if p.start is not None:
            assert res.order[0] == p.start, name
        assert res.length == pytest.approx(path_length(p.dist, res.order, p.closed), abs=1e-9)
        assert res.length >= opt - 1e-9 * max(1.0, opt), name
        if res.optimal:
            assert res.length == pytest.approx(opt, abs=1e-9), name
        assert res.time_s >= 0 and math.isfinite(res.length)


@pytest.mark.parametrize("name", [n for n, s in SEQUENCERS.items() if s.deterministic])
def test_deterministic_sequencers_repeat(name: str) -> None:
    p = random_problem(14, 8, start=3)
    a = solve_sequence(p, name, rng=5)
    b = solve_sequence(p, name, rng=5)
    assert (a.order, a.length, a.history) == (b.order, b.length, b.history)


@pytest.mark.parametrize("name", [n for n, s in SEQUENCERS.items() if s.deterministic])
def test_without_a_generator_the_same_call_gives_the_same_order(name: str) -> None:
    """No ``rng`` means seed 0, never fresh entropy: same seed, same result (issue 10).

    ``ils``: its descent alone (no kicks) from the start the generator draws, on 60 nodes,
    where other seeds end on other orders, so fresh entropy would show. (On 30 nodes, as
    before, every seed ends on the same order, with or without kicks: that could not fail.)
    ``auto``: 17 nodes, the fewest it sends to ``ils`` (with its default budget)."""
    n, params = (12 if SEQUENCERS[name].exact else 30), None
    if name == "auto":
        n = 17
    if name == "ils":
        n, params = 60, ILSParams(kicks=0)
    p = random_problem(n, 3)
    a, b = solve_sequence(p, name, params), solve_sequence(p, name, params)
    assert (a.order, a.length) == (b.order, b.length)
    c = SEQUENCERS[name](p, params, None)
    assert c.order == a.order
    assert solve_sequence(p, name, params, rng=0).order == a.order
    if name == "ils":
        assert any(solve_sequence(p, name, params, rng=s).order != a.order for s in (1, 2, 3))


def test_auto_selects_by_size() -> None:
    small = solve_sequence(random_problem(16, 0), "auto", rng=0)
    assert small.stats["selected"] == "exact" and small.optimal
    big = solve_sequence(random_problem(17, 0), "auto", rng=0)
    assert big.stats["selected"] == "ils" and not big.optimal
    assert big.sequencer == "auto"
    alt = solve_sequence(random_problem(17, 0), "auto", {"large_scale": "pso"}, rng=0)
    assert alt.stats["selected"] == "pso"
