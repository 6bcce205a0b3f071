"""Tour-improvement kernel: every move keeps a valid tour, gains exactly what it reports and
keeps the edge-length array right; the journal undoes any sequence of moves."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from weldpath.sequencing import tour_moves as tm
from weldpath.sequencing.length import route_length

EPS = 1e-9


@dataclass
class State:
    """A tour with its inverse, edge lengths, journal and scratch arrays."""

    d: np.ndarray
    nb: np.ndarray
    nbd: np.ndarray
    t: np.ndarray
    pos: np.ndarray
    w: np.ndarray
    jour: np.ndarray
    jn: np.ndarray
    buf: np.ndarray
    wbuf: np.ndarray

    @property
    def length(self) -> float:
        return float(route_length(self.d, self.t, True))

    def valid(self) -> bool:
        """``t`` is a permutation, ``pos`` its inverse and ``w`` its edge lengths."""
        n = self.t.shape[0]
        w = np.empty(n)
        tm.edge_lengths(self.d, self.t, w)
        return (
            sorted(self.t.tolist()) == list(range(n))
            and bool((self.pos[self.t] == np.arange(n)).all())
            and bool(np.allclose(self.w, w, rtol=0, atol=1e-12))
        )

    def undo(self, mark: int = 0) -> None:
        tm.undo(self.d, self.t, self.pos, self.w, self.jour, self.jn, mark, self.buf, self.wbuf)


@st.composite
def states(draw: st.DrawFn, k: int = 8) -> State:
    """A random Euclidean or non-metric instance and a random tour."""
    n = draw(st.integers(8, 40))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if draw(st.booleans()):
        pts = rng.random((n, 2))
        d = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    else:
        a = np.triu(rng.random((n, n)), 1)
        d = a + a.T
    nb = tm.neighbour_lists(d, min(k, n - 1))
    t = rng.permutation(n).astype(np.int64)
    pos = np.empty(n, dtype=np.int64)
    pos[t] = np.arange(n)
    w = np.empty(n)
    tm.edge_lengths(d, t, w)
    return State(
        d,
        nb,
        tm.candidate_lengths(d, nb),
        t,
        pos,
        w,
        np.empty((4096, 4), dtype=np.int64),
        np.zeros(1, dtype=np.int64),
        np.empty(n, dtype=np.int64),
        np.empty(n),
    )


def edges(t: np.ndarray) -> set[frozenset[int]]:
    """The undirected edges of a closed tour."""
    return {frozenset((int(a), int(b))) for a, b in zip(t, np.roll(t, -1), strict=True)}


@settings(max_examples=60, deadline=None)
@given(states(), st.integers(0, 10**6), st.booleans())
def test_flip_replaces_exactly_two_edges(s: State, pick: int, backward: bool) -> None:
    n = s.t.shape[0]
    i, j = pick % n, (pick // n) % n
    if (j - i) % n < 2 or (i - j) % n < 2:
        return
    step = -1 if backward else 1
    a, b = int(s.t[i]), int(s.t[(i + step) % n])
    c, e = int(s.t[j]), int(s.t[(j + step) % n])
    before = edges(s.t)
    tm.flip(s.d, s.t, s.pos, s.w, a, b, c, e, s.jour, s.jn)
    assert s.valid()
    after = edges(s.t)
    assert before - after == {frozenset((a, b)), frozenset((c, e))}
    assert after - before == {frozenset((a, c)), frozenset((b, e))}


@settings(max_examples=80, deadline=None)
@given(states(), st.integers(0, 10**6), st.integers(1, 3), st.booleans())
def test_move_segment_inserts_the_segment_between_the_two_nodes(
    s: State, pick: int, k: int, rev: bool
) -> None:
    """Or-opt bookkeeping: the segment leaves its place (its neighbours joined) and sits between
    u and v in the orientation asked for; the length changes by exactly those edges."""
    n = s.t.shape[0]
    i = pick % n
    f, last = int(s.t[i]), int(s.t[(i + k - 1) % n])
    p, nx = int(s.t[(i - 1) % n]), int(s.t[(i + k) % n])
    j = (i + k + (pick // n) % (n - k - 1)) % n  # u anywhere outside the segment but before p
    u, v = int(s.t[j]), int(s.t[(j + 1) % n])
    before, length = edges(s.t), s.length
    tm.move_segment(s.d, s.t, s.pos, s.w, f, k, u, rev, s.buf, s.wbuf, s.jour, s.jn)
    assert s.valid()
    a, b = (last, f) if rev else (f, last)  # the ends next to u and v
    removed = {frozenset((p, f)), frozenset((last, nx)), frozenset((u, v))}
    added = {frozenset((p, nx)), frozenset((u, a)), frozenset((b, v))}
    assert edges(s.t) == (before - removed) | added
    delta = s.d[p, nx] + s.d[u, a] + s.d[b, v] - s.d[p, f] - s.d[last, nx] - s.d[u, v]
    assert abs(s.length - length - delta) <= 1e-9


@settings(max_examples=60, deadline=None)
@given(states(k=6))
def test_or_opt_moves_gain_exactly_what_they_report(s: State) -> None:
    """Every Or-opt move found from every node keeps a valid tour and its reported gain is the
    recomputed length difference; a node without a move leaves the tour alone."""
    out = np.empty(8, dtype=np.int64)
    moved = 0
    for a in range(s.t.shape[0]):
        length, before = s.length, edges(s.t)
        gain = tm.try_or_opt(
            s.d, s.nb, s.nbd, s.t, s.pos, s.w, a, EPS, s.buf, s.wbuf, s.jour, s.jn, out
        )
        assert s.valid()
        assert abs(length - s.length - gain) <= 1e-9
        if gain > 0:
            moved += 1
            changed = before ^ edges(s.t)
            assert len(before - edges(s.t)) <= 3
            assert set().union(*changed) <= {int(x) for x in out[:6]}
        else:
            assert edges(s.t) == before
    assert moved > 0  # a random tour always has an improving segment move


@settings(max_examples=60, deadline=None)
@given(states(), st.integers(1, 10), st.integers(1, 8))
def test_lk_move_gain_is_exact_or_tour_unchanged(s: State, depth: int, width: int) -> None:
    out = np.empty(4 * depth + 8, dtype=np.int64)
    cnt = np.zeros(1, dtype=np.int64)
    rem = np.empty((2 * depth + 2, 2), dtype=np.int64)
    add = np.empty((2 * depth + 2, 2), dtype=np.int64)
    moved = 0
    for a in range(s.t.shape[0]):
        length, before, mark = s.length, s.t.copy(), int(s.jn[0])
        gain = tm.lk_move(
            s.d, s.nb, s.nbd, s.t, s.pos, s.w, a, EPS, depth, width, s.buf, s.wbuf, s.jour,
            s.jn, rem, add, out, cnt,
        )  # fmt: skip
        assert s.valid()
        if gain > 0:
            moved += 1
            assert abs(length - s.length - gain) <= 1e-9
            changed = edges(before) ^ edges(s.t)
            assert set().union(*changed) <= {int(x) for x in out[: cnt[0]]}
        else:
            assert (s.t == before).all() and s.jn[0] == mark  # undone through the journal
    assert moved > 0


@settings(max_examples=60, deadline=None)
@given(states(), st.lists(st.integers(0, 10**6), min_size=1, max_size=12))
def test_journal_undoes_any_sequence_of_moves_and_kicks(s: State, picks: list[int]) -> None:
    """2-opt moves, Or-opt moves and block kicks in any order, undone newest first, give back
    the very same array (not only the same cyclic tour)."""
    start = s.t.copy()
    n = s.t.shape[0]
    out = np.empty(8, dtype=np.int64)
    for x in picks:
        a = x % n
        if x % 3 == 0:
            tm.try_two_opt(s.d, s.nb, s.nbd, s.t, s.pos, s.w, a, EPS, s.jour, s.jn, out)
        elif x % 3 == 1:
            tm.try_or_opt(
                s.d, s.nb, s.nbd, s.t, s.pos, s.w, a, EPS, s.buf, s.wbuf, s.jour, s.jn, out
            )
        else:
            # (the kernel's own rule: l1, l2 >= 1, l3 >= 0, l1 + l2 + l3 + 2 <= n)
            room = (n - 2) // 3
            l1, l2, l3 = 1 + x % room, 1 + (x // room) % room, (x // room**2) % (room + 1)
            tm.segment_kick(s.d, s.t, s.pos, s.w, a, l1, l2, l3, s.buf, s.wbuf, s.jour, s.jn, out)
        assert s.valid()
    s.undo()
    assert (s.t == start).all() and s.valid()


@settings(max_examples=80, deadline=None)
@given(states(), st.integers(0, 2**32 - 1))
def test_segment_kick_changes_its_edges_by_its_delta(s: State, seed: int) -> None:
    n = s.t.shape[0]
    rng = np.random.default_rng(seed)
    room = (n - 2) // 3
    l1, l2, l3 = (int(v) for v in rng.integers(1, room + 1, 3))
    if rng.random() < 0.3:
        l3 = 0  # a block swap
    i = int(rng.integers(n))
    out = np.empty(8, dtype=np.int64)
    length, before = s.length, edges(s.t)
    delta = tm.segment_kick(s.d, s.t, s.pos, s.w, i, l1, l2, l3, s.buf, s.wbuf, s.jour, s.jn, out)
    assert s.valid()
    assert abs(s.length - length - delta) <= 1e-9
    after = edges(s.t)
    assert len(before - after) == len(after - before) <= (4 if l3 else 3)
    assert set().union(*(before ^ after)) <= {int(x) for x in out}


def brute_best_two_opt(d: np.ndarray, t: np.ndarray) -> float:
    """The best 2-opt gain over all pairs of tour edges."""
    n = t.shape[0]
    best = 0.0
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            a, b, c, e = t[i], t[i + 1], t[j], t[(j + 1) % n]
            best = max(best, d[a, b] + d[c, e] - d[a, c] - d[b, e])
    return best


def brute_best_or_opt(d: np.ndarray, t: np.ndarray) -> float:
    """The best gain of moving a segment of 1-3 nodes to any other edge, in either
    orientation, over the moves that pass the gain criterion: the segment's end ``e`` that
    joins node ``c`` must leave a positive partial gain ``g0 - d(e, c)``, where ``g0`` is what
    taking the segment out saves. (An improving move can fail that from both ends; the search
    does not try it, as in every neighbour-list Or-opt.)"""
    n = t.shape[0]
    best = 0.0
    for i in range(n):
        for k in range(1, 4):
            f, last = t[i], t[(i + k - 1) % n]
            p, nx = t[(i - 1) % n], t[(i + k) % n]
            g0 = d[p, f] + d[last, nx] - d[p, nx]
            for s in range(n - k - 1):
                u, v = t[(i + k + s) % n], t[(i + k + s + 1) % n]
                for e, o in ((f, last), (last, f)):
                    for c, c2 in ((u, v), (v, u)):
                        if g0 - d[e, c] > 1e-9:
                            best = max(best, g0 - d[e, c] + d[c, c2] - d[o, c2])
    return best


@settings(max_examples=25, deadline=None)
@given(states(), st.integers(0, 8), st.booleans())
def test_full_candidate_descent_ends_at_a_local_optimum(s: State, depth: int, or_opt: bool) -> None:
    """With every node a candidate, repeated descents stop only at a 2-opt optimum, with Or-opt
    also where no 1-3 node insertion (either orientation) that passes the gain criterion is
    left; with 3-opt steps (depth >= 1) too.

    (Both are complete under the gain criterion: some rotation of an improving move has
    positive partial gains, and the search tries every node as t1 in both directions. One
    descent may stop short: its don't-look bits leave a node whose own edges did not change,
    while a move only that node starts may have appeared elsewhere (found on 101 of 3,000 random
    instances). So the descent is repeated, every node active again, until a pass changes
    nothing: then no move is left, and no pass lengthens the tour. The 3-opt steps are not
    complete for segment insertion of any length: on one non-metric 19-node instance a
    settled depth-1 descent leaves an insertion gaining 0.09, so that is not asserted.)
    """
    n = s.t.shape[0]
    nb = tm.neighbour_lists(s.d, n - 1)
    nbd = tm.candidate_lengths(s.d, nb)
    length = math.inf
    for _ in range(100):
        before = s.t.copy()
        again = tm.local_optimum(s.d, nb, nbd, s.t, EPS, or_opt, depth, 8)
        assert again <= length + 1e-9
        length = again
        if (s.t == before).all():
            break
    else:
        raise AssertionError("the descent did not settle in 100 passes")
    assert sorted(s.t.tolist()) == list(range(n))
    assert abs(length - route_length(s.d, s.t, True)) <= 1e-9
    assert brute_best_two_opt(s.d, s.t) <= 1e-7
    if or_opt:
        assert brute_best_or_opt(s.d, s.t) <= 1e-7


def ils_state(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A random Euclidean instance, its candidates and a locally optimal tour."""
    pts = np.random.default_rng(seed).random((n, 2))
    d = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    nb = tm.neighbour_lists(d, 8)
    nbd = tm.candidate_lengths(d, nb)
    t = tm.nearest_neighbour_tour(d, 0)
    tm.local_optimum(d, nb, nbd, t, EPS, True, 6, 8)
    return d, nb, nbd, t


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.05), st.integers(0, 300), st.booleans())
def test_kicked_search_keeps_its_books(seed: int, slack: float, restart: int, or_opt: bool) -> None:
    """Whatever is accepted (ties, slack, restarts), the best tour's length is the one the
    kernel reports, the walk's tour stays within the slack of its record, and the walk never
    gets a longer best tour than the one it started from."""
    d, nb, nbd, t = ils_state(60, seed)
    rng = np.random.default_rng(seed)
    start = route_length(d, t, True)
    best = t.copy()
    fs = np.array([start, start])
    ist = np.zeros(3, dtype=np.int64)
    kicks = np.column_stack([rng.integers(0, 60, 400), rng.integers(1, 9, (400, 3))])
    spare = np.column_stack([rng.integers(0, 60, 64), rng.integers(1, 19, (64, 3))])
    better = tm.iterated_local_search(
        d, nb, nbd, t, best, fs, ist, kicks, spare, EPS, or_opt, 4, 8, 0, slack, restart, 8
    )
    assert sorted(best.tolist()) == list(range(60)) and sorted(t.tolist()) == list(range(60))
    assert abs(route_length(d, best, True) - fs[0]) <= 1e-9
    assert fs[0] <= start + 1e-12 and (better > 0) == (fs[0] < start - EPS)
    assert route_length(d, t, True) <= fs[1] + slack + 1e-9
    assert (ist[2] > 0) == (restart > 0 and ist[1] > 0)


def test_kicked_search_improves_a_local_optimum() -> None:
    d, nb, nbd, t = ils_state(200, 3)
    start = route_length(d, t, True)
    rng = np.random.default_rng(3)
    best = t.copy()
    fs = np.array([start, start])
    ist = np.zeros(3, dtype=np.int64)
    kicks = np.column_stack([rng.integers(0, 200, 3000), rng.integers(1, 30, (3000, 3))])
    spare = np.empty((0, 4), dtype=np.int64)
    better = tm.iterated_local_search(
        d, nb, nbd, t, best, fs, ist, kicks, spare, EPS, True, 6, 8, 0, 0.0, 0, 16
    )
    assert better > 0 and fs[0] < start
    assert abs(route_length(d, best, True) - fs[0]) <= 1e-9


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 40), st.integers(1, 12), st.integers(0, 2**32 - 1), st.integers(1, 6))
def test_neighbour_lists_are_a_stable_sort_of_each_row(
    n: int, k: int, seed: int, levels: int
) -> None:
    """The k nearest other nodes, nearest first, ties by lowest index (few distinct values,
    so many ties), never the node itself."""
    a = np.random.default_rng(seed).integers(0, levels, (n, n)).astype(np.float64)
    d = np.triu(a, 1) + np.triu(a, 1).T
    got = tm.neighbour_lists(d, k)
    for i in range(n):
        row = d[i].copy()
        row[i] = np.inf
        want = [j for j in np.argsort(row, kind="stable") if j != i][: min(k, n - 1)]
        assert got[i].tolist() == want
