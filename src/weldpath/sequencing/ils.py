"""Large-scale sequencer: iterated local search (2-opt, Or-opt, Lin-Kernighan on 3-opt steps).

The route is solved as a closed tour: an open path with free ends gets a dummy node at
distance 0 from every joint; a fixed start gets a dummy at 0 from the start and ``C`` (more
than any leg) from the others, so the optimum always puts the dummy next to the start.
Missing legs cost the :func:`~weldpath.sequencing.base.penalised` penalty. The search starts
from a nearest-neighbour tour and descends over the ``neighbours`` nearest candidates with
2-opt, Or-opt and Lin-Kernighan moves built from sequential 3-opt steps (segment insertion of
any length among them), all in one queue-driven descent (:mod:`weldpath.sequencing.tour_moves`).
It then repeats "kick, re-descend around the kicked nodes, keep if not much longer than the
walk's record" (Lourenço, Martin & Stützle's iterated local search with record-to-record
acceptance), restarting the walk from the best tour when it stops improving.

All randomness (the first node, every kick, every restart) comes from the caller's Generator in
chunks, so a seed fixes the result as long as the kick budget or the stall rule (``patience``
kicks without an improvement), not ``time_limit_s``, ends the search (``stats["stopped_by"]``
says which). ``engine = "or-opt"`` is the same search with 2-opt and Or-opt moves only.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from weldpath.errors import ParameterError
from weldpath.sequencing import tour_moves as ls
from weldpath.sequencing.base import SequenceProblem, SequenceResult, make_result, penalised
from weldpath.sequencing.exact import ExactParams, ExactSequencer
from weldpath.sequencing.length import route_length
from weldpath.util import progress
from weldpath.util.builder import check_types

log = logging.getLogger(__name__)

#: Perturbations: a double bridge of three consecutive tour blocks (x B C D y -> x D C B y),
#: a swap of two adjacent blocks (a 3-change), or a double bridge between nodes found by random
#: walks on the candidate graph.
KICKS = ("segment-bridge", "segment-swap", "double-bridge")

#: Move sets of the one kernel: ``lk`` (2-opt, Or-opt and Lin-Kernighan moves of up to
#: ``lk_depth`` 3-opt steps) or ``or-opt`` (2-opt and Or-opt only, the classic fast recipe; the
#: name of the former separate kernel, kept so that configurations naming it still load).
ENGINES = ("lk", "or-opt")


@dataclass(frozen=True)
class ILSParams:
    """Iterated-local-search settings (values measured on pr1002 and pr2392 at the time the
    previous search took, docs/sequencing.md "Issue 18, item 4").

    Budget and stops. ``kicks``: kick budget; ``None`` = ``clamp(15 n, 10 000, 150 000)``.
    ``patience``: stop after this many kicks in a row without a new best tour (counted in
    whole chunks, so it is as reproducible as the budget); ``None`` = ``clamp(10 n, 5000,
    50 000)``, 0 = run the whole budget. ``time_limit_s``: a wall-clock cap checked between
    chunks of ``chunk`` kicks (stopping on it is not reproducible). ``exact_below``: problems
    with fewer nodes go to Held-Karp instead. ``warm``: the fraction of the kick budget used
    when the problem gives an ``initial`` order to start from (the matrix changed little since
    that order was found).

    Moves. ``neighbours``: candidate list length (10: better than 8 on pr1002 at the same
    time). ``or_opt``: try moving segments of 1-3 nodes (either orientation) after
    2-opt. ``three_opt``: add the Lin-Kernighan move; ``lk_depth``: its most 3-opt steps
    (0 or 1: plain sequential 3-opt; 6: better than 1-5 on pr1002, 10 no better); ``lk_width``:
    candidates scanned by its steps after the first. ``engine``: one of :data:`ENGINES`;
    ``or-opt`` switches the 3-opt and Lin-Kernighan moves off and kicks blocks of up to
    ``block`` nodes.

    Kicks and acceptance. ``kick``: one of :data:`KICKS` (``walk``: random-walk steps per cut
    node for ``double-bridge``). ``max_segment``: longest block of a block kick (50: blocks
    of 30 were worse, of 100 no better per second). ``global_every``: one kick in this many
    (on average) takes blocks of up to a third of the tour instead, reconnecting distant parts
    (16: pr1002 after 20 000 kicks went from +0.16 to +0.01 % median; 0 = never). ``band``:
    a kicked tour is kept when it is at most ``band`` times the mean nearest-neighbour leg
    longer than the best tour of the current walk (record-to-record travel; 0 keeps ties
    only). ``restart``: after ``restart_after`` kicks (``None`` = ``max(n // 2, 100)``)
    without a better walk record the walk restarts from the best tour, kicked by
    ``restart_kicks`` block double bridges of up to ``restart_segment`` nodes.
    """

    kicks: int | None = None
    time_limit_s: float = 60.0
    neighbours: int = 10
    max_segment: int = 50
    chunk: int = 2000
    exact_below: int = 10
    warm: float = 0.1
    three_opt: bool = True
    kick: str = "segment-bridge"
    walk: int = 1
    lk_depth: int = 6
    engine: str = "lk"
    block: int = 50
    band: float = 0.5
    patience: int | None = None
    restart: bool = True
    or_opt: bool = True
    lk_width: int = 8
    global_every: int = 16
    restart_after: int | None = None
    restart_kicks: int = 16
    restart_segment: int = 300

    def __post_init__(self) -> None:
        check_types(self)
        if self.kicks is not None and self.kicks < 0:
            raise ParameterError("ils kicks must be >= 0")
        if self.time_limit_s <= 0 or self.neighbours < 1 or self.max_segment < 1 or self.chunk < 1:
            raise ParameterError("ils needs time_limit_s > 0, neighbours, max_segment, chunk >= 1")
        if not 0.0 < self.warm <= 1.0:
            raise ParameterError("ils warm must be in (0, 1]")
        if not 0 <= self.exact_below <= 17:
            raise ParameterError("ils exact_below must be in 0..17 (Held-Karp memory)")
        if self.kick not in KICKS:
            raise ParameterError(f"ils kick must be one of {', '.join(KICKS)}, not {self.kick!r}")
        if self.walk < 1:
            raise ParameterError("ils walk must be >= 1")
        if not 0 <= self.lk_depth <= 50:
            raise ParameterError("ils lk_depth must be in 0..50")
        if self.lk_width < 1:
            raise ParameterError("ils lk_width must be >= 1")
        if self.engine not in ENGINES:
            raise ParameterError(
                f"ils engine must be one of {', '.join(ENGINES)}, not {self.engine!r}"
            )
        if self.block < 1 or self.band < 0:
            raise ParameterError("ils needs block >= 1 and band >= 0")
        if self.patience is not None and self.patience < 0:
            raise ParameterError("ils patience must be >= 0")
        if self.global_every < 0:
            raise ParameterError("ils global_every must be >= 0")
        if self.restart_after is not None and self.restart_after < 1:
            raise ParameterError("ils restart_after must be >= 1")
        if self.restart_kicks < 1 or self.restart_segment < 1:
            raise ParameterError("ils needs restart_kicks >= 1 and restart_segment >= 1")

    def stall_limit(self, n: int) -> int:
        """Kicks in a row without an improvement that end the search (0: never)."""
        if self.patience is not None:
            return self.patience
        return int(min(max(10 * n, 5000), 50_000))

    def kick_budget(self, n: int) -> int:
        """The number of kicks for an n-node problem."""
        if self.kicks is not None:
            return self.kicks
        return int(min(max(15 * n, 10_000), 150_000))

    def restart_limit(self, n: int) -> int:
        """Kicks without a better walk record that restart the walk (0: never)."""
        if not self.restart:
            return 0
        if self.restart_after is not None:
            return self.restart_after
        return int(max(n // 2, 100))

    def depth(self) -> int:
        """The kernel's Lin-Kernighan depth: 0 (no 3-opt moves), else at least 1."""
        if self.engine == "or-opt" or not self.three_opt:
            return 0
        return max(self.lk_depth, 1)


def closed_form(problem: SequenceProblem) -> tuple[np.ndarray, int, float]:
    """The closed-tour matrix for ``problem``, the dummy index (-1 if none) and the penalty."""
    d, penalty = penalised(problem.dist)
    if problem.closed:
        return d, -1, penalty
    n = problem.n
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = d
    if problem.start is not None:
        big = float(d.max()) + 1.0
        aug[n, :n] = big
        aug[:n, n] = big
        aug[n, problem.start] = aug[problem.start, n] = 0.0
    return aug, n, penalty


def tour_to_order(tour: np.ndarray, dummy: int) -> np.ndarray:
    """Cut a closed tour at the dummy node (no-op when there is none)."""
    if dummy < 0:
        return tour
    k = int(np.flatnonzero(tour == dummy)[0])
    return np.concatenate([tour[k + 1 :], tour[:k]])


class ILSSequencer:
    """Iterated local search in Numba: the default for more than ``exact``'s joint limit."""

    name: ClassVar[str] = "ils"
    stochastic: ClassVar[bool] = True
    exact: ClassVar[bool] = False
    deterministic: ClassVar[bool] = True
    params_type: ClassVar[type[ILSParams]] = ILSParams

    def __call__(
        self,
        problem: SequenceProblem,
        params: ILSParams | None = None,
        rng: np.random.Generator | None = None,
    ) -> SequenceResult:
        """Search for a short order; history holds the best length after each chunk."""
        p = params or ILSParams()
        gen = rng if rng is not None else np.random.default_rng(0)  # same call, same order
        t0 = time.perf_counter()
        if problem.n < p.exact_below:
            res = ExactSequencer()(problem, ExactParams(max_joints=max(problem.n, 2)))
            stats = {**res.stats, "solved_by": "exact (n < exact_below)"}
            return make_result(
                problem,
                res.order,
                sequencer=self.name,
                optimal=True,
                time_s=time.perf_counter() - t0,
                iterations=0,
                stats=stats,
            )
        d, dummy, penalty = closed_form(problem)
        d = np.ascontiguousarray(d, dtype=np.float64)
        m = d.shape[0]
        finite = d[d < penalty]
        eps = 1e-9 * max(float(finite.max()) if finite.size else 1.0, 1e-12)
        nb = ls.neighbour_lists(d, p.neighbours)
        nbd = ls.candidate_lengths(d, nb)
        first = int(gen.integers(m))
        budget = p.kick_budget(m)
        if problem.initial is not None:  # warm start: the order given, as a closed tour
            tour = np.array(
                problem.initial if dummy < 0 else (dummy, *problem.initial), dtype=np.int64
            )
            budget = max(p.chunk, int(p.warm * budget)) if p.kicks is None else budget
        else:
            tour = ls.nearest_neighbour_tour(d, first)
        orr = p.engine == "or-opt"
        depth = p.depth()
        use_or = orr or p.or_opt
        three = p.kick != "segment-swap"
        cap = (m - 2) // 3 if three else (m - 2) // 2  # the blocks and two ends must fit
        seg = max(1, min(p.block if orr else p.max_segment, cap))
        big = max(1, cap)
        walk = p.walk if p.kick == "double-bridge" else 0
        restart_after = p.restart_limit(m)
        patience = p.stall_limit(m)
        length = ls.local_optimum(d, nb, nbd, tour, eps, use_or, depth, p.lk_width)
        best_tour = tour.copy()
        slack = p.band * self._nearest_scale(d, nb, dummy, penalty)
        fs = np.array([length, length])  # best length, the walk's record
        ist = np.zeros(3, dtype=np.int64)  # kicks since the record improved, spare used, restarts
        history: list[float] = []
        done = improving = stall = 0
        stopped_by = "kicks"
        shown = progress.bar(budget, f"sequence ({self.name}, {m} nodes)", "kick")
        while done < budget and m >= 8:
            size = min(p.chunk, budget - done)
            kicks = self._kicks(gen, size, m, nb.shape[1], seg, big, walk, three, p.global_every)
            rows = (size // restart_after + 1) * p.restart_kicks if restart_after else 0
            spare = np.empty((rows, 4), dtype=np.int64)
            spare[:, 0] = gen.integers(0, m, size=rows)
            spare[:, 1:] = gen.integers(1, max(1, min(p.restart_segment, cap)) + 1, (rows, 3))
            ist[1] = 0
            better = ls.iterated_local_search(
                d,
                nb,
                nbd,
                tour,
                best_tour,
                fs,
                ist,
                kicks,
                spare,
                eps,
                use_or,
                depth,
                p.lk_width,
                walk,
                slack,
                restart_after,
                p.restart_kicks,
            )
            done += size
            improving += better
            stall = 0 if better else stall + size
            shown.update(size)
            history.append(self._real(float(fs[0]), dummy, problem, d, penalty))
            if done >= budget:
                break
            if patience and stall >= patience:
                stopped_by = "stall"
                break
            if time.perf_counter() - t0 > p.time_limit_s:
                stopped_by = "time"
                log.info(
                    "ils stopped on its %.1f s time limit after %d kicks", p.time_limit_s, done
                )
                break
        shown.close()
        if route_length(d, best_tour, True) <= route_length(d, tour, True):
            tour = best_tour
        order = tour_to_order(tour, dummy)
        result = make_result(
            problem,
            order,
            sequencer=self.name,
            time_s=time.perf_counter() - t0,
            iterations=done,
            history=history,
            stats={
                "kicks": done,
                "improving_kicks": improving,
                "restarts": int(ist[2]),
                "stopped_by": stopped_by,
                "warm_start": problem.initial is not None,
                "neighbours": min(p.neighbours, m - 1),
                "max_segment": seg,
                "kick": p.kick,
                "or_opt": use_or,
                "three_opt": depth > 0,
                "lk_depth": depth,
                "engine": p.engine,
            },
        )
        if result.stats["missing_legs"]:
            log.warning("ils order uses %d missing legs", result.stats["missing_legs"])
        return result

    @staticmethod
    def _kicks(
        gen: np.random.Generator,
        size: int,
        m: int,
        k: int,
        seg: int,
        big: int,
        walk: int,
        three: bool,
        global_every: int,
    ) -> np.ndarray:
        """One chunk of kick rows for :func:`tour_moves.iterated_local_search`."""
        if walk > 0:  # a start node and the random-walk choices
            kicks = np.empty((size, 1 + 3 * walk), dtype=np.int64)
            kicks[:, 0] = gen.integers(0, m, size=size)
            kicks[:, 1:] = gen.integers(0, k, size=(size, 3 * walk))
            return kicks
        kicks = np.empty((size, 4), dtype=np.int64)  # (i, l1, l2, l3)
        kicks[:, 0] = gen.integers(0, m, size=size)
        kicks[:, 1:] = gen.integers(1, seg + 1, size=(size, 3))
        if global_every > 0:
            glob = gen.integers(0, global_every, size=size) == 0
            kicks[glob, 1:] = gen.integers(1, big + 1, size=(int(glob.sum()), 3))
        if not three:
            kicks[:, 3] = 0
        return kicks

    @staticmethod
    def _nearest_scale(d: np.ndarray, nb: np.ndarray, dummy: int, penalty: float) -> float:
        """Mean leg from a joint to its nearest other joint (finite legs; the unit of ``band``).

        The dummy node of an open route is every joint's nearest candidate (at 0) and is
        skipped, so the unit is a real leg for every route shape."""
        rows = np.arange(d.shape[0]) if dummy < 0 else np.arange(dummy)
        if nb.shape[1] == 0 or rows.size == 0:
            return 0.0
        near = nb[rows, 0]
        if dummy >= 0 and nb.shape[1] > 1:
            near = np.where(near == dummy, nb[rows, 1], near)
        first = d[rows, near]
        first = first[(first < penalty) & (near != dummy)]
        return float(first.mean()) if first.size else 0.0

    @staticmethod
    def _real(
        length: float, dummy: int, problem: SequenceProblem, d: np.ndarray, penalty: float
    ) -> float:
        """Tour length in problem units (drop the fixed-start dummy's constant leg)."""
        if dummy >= 0 and problem.start is not None:
            length -= float(d[dummy].max())
        return math.inf if length >= penalty else float(length)
