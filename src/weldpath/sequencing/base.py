"""Data types shared by every weld-sequence solver.

A :class:`SequenceProblem` is a symmetric leg-length matrix (``inf`` = no collision-free leg)
plus the route shape (free ends, fixed first joint, closed tour). A :class:`Sequencer` turns
it into a :class:`SequenceResult`. Helpers here keep the route conventions in one place:
:func:`path_length`, the home-node trick (:func:`with_home` / :func:`strip_node`), the
finite penalty that stands in for missing legs inside the solvers (:func:`penalised`) and
:func:`make_result`, which every sequencer uses to check and package its answer.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from weldpath.errors import ParameterError

SYMMETRY_RTOL = 1e-9
SYMMETRY_ATOL = 1e-9


@dataclass(frozen=True, eq=False)
class SequenceProblem:
    """Leg lengths between joints and the shape of the route to find.

    ``dist[i, j]`` is the length of the (collision-free) leg between joints ``i`` and ``j``;
    ``np.inf`` marks a pair with no leg. The diagonal is ignored (stored as 0). ``start`` fixes
    the first joint; ``closed`` asks for a tour that returns to its first joint, whose
    closing leg then counts in the length. The matrix is copied and made read-only.
    ``initial`` is an order to start from (a permutation of the nodes), for sequencers that
    improve an order (ILS): lazy leg planning re-sequences a matrix that changed in a few
    entries, and starting from the last order saves most of the work.
    """

    dist: np.ndarray
    ids: tuple[str, ...]
    start: int | None = None
    closed: bool = False
    initial: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        d = np.array(self.dist, dtype=np.float64, copy=True)
        if d.ndim != 2 or d.shape[0] != d.shape[1]:
            raise ParameterError(f"distance matrix must be square, got shape {d.shape}")
        n = d.shape[0]
        if n < 2:
            raise ParameterError(f"a sequence needs at least 2 joints, got {n}")
        np.fill_diagonal(d, 0.0)
        if np.isnan(d).any():
            raise ParameterError("distance matrix contains NaN")
        if (d < 0).any():
            raise ParameterError("distance matrix contains negative lengths")
        inf = np.isinf(d)
        if not np.array_equal(inf, inf.T):
            raise ParameterError("distance matrix is not symmetric: missing legs differ i->j, j->i")
        fin = np.where(inf, 0.0, d)
        if not np.allclose(fin, fin.T, rtol=SYMMETRY_RTOL, atol=SYMMETRY_ATOL):
            i, j = np.unravel_index(np.argmax(np.abs(fin - fin.T)), fin.shape)
            raise ParameterError(
                f"distance matrix is not symmetric: d[{i},{j}]={d[i, j]!r} "
                f"vs d[{j},{i}]={d[j, i]!r}"
            )
        d = np.where(inf, np.inf, 0.5 * (fin + fin.T))
        d.flags.writeable = False
        ids = tuple(str(i) for i in self.ids)
        if len(ids) != n:
            raise ParameterError(f"{len(ids)} ids for a {n} x {n} distance matrix")
        if len(set(ids)) != n:
            raise ParameterError("joint ids must be unique")
        if self.start is not None and not 0 <= int(self.start) < n:
            raise ParameterError(f"start {self.start} is not a node index in 0..{n - 1}")
        object.__setattr__(self, "dist", d)
        object.__setattr__(self, "ids", ids)
        object.__setattr__(self, "start", None if self.start is None else int(self.start))
        object.__setattr__(self, "closed", bool(self.closed))
        if self.initial is not None:
            order = tuple(int(v) for v in self.initial)
            if sorted(order) != list(range(n)):
                raise ParameterError(f"initial order is not a permutation of 0..{n - 1}")
            object.__setattr__(self, "initial", order)

    @property
    def n(self) -> int:
        """Number of nodes."""
        return int(self.dist.shape[0])

    @classmethod
    def from_points(
        cls,
        points: np.ndarray | Sequence[Sequence[float]],
        ids: Sequence[str] | None = None,
        start: int | None = None,
        closed: bool = False,
    ) -> SequenceProblem:
        """Problem with straight-line (Euclidean) legs between ``points`` (n, dim)."""
        p = np.asarray(points, dtype=np.float64)
        dist = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(axis=-1))
        names = tuple(ids) if ids is not None else tuple(str(i + 1) for i in range(len(p)))
        return cls(dist, names, start=start, closed=closed)


@dataclass(frozen=True)
class SequenceResult:
    """A visiting order and how it was found.

    ``order`` is a permutation of ``range(n)`` (``order[0] == start`` when a start is fixed);
    ``length`` is the open-path length plus the closing leg for closed problems (``inf`` if
    the order uses a missing leg, see ``stats["missing_legs"]``). ``history`` holds the best
    length after each iteration of a stochastic method (may be empty). ``optimal`` is True
    only when the method proved the order optimal.
    """

    order: tuple[int, ...]
    length: float
    time_s: float
    iterations: int
    history: tuple[float, ...]
    optimal: bool
    sequencer: str
    stats: dict[str, float | int | str] = field(default_factory=dict)

    def order_ids(self, problem: SequenceProblem) -> tuple[str, ...]:
        """The order as joint ids."""
        return tuple(problem.ids[i] for i in self.order)


@runtime_checkable
class Sequencer(Protocol):
    """A weld-sequence solver: ``sequencer(problem, params, rng) -> SequenceResult``.

    ``stochastic``: uses the random generator; ``exact``: proves optimality;
    ``deterministic``: same problem, params and seed give the same result (a time-limited
    search that may stop on the clock is not). ``params_type`` is the frozen params dataclass.
    """

    name: ClassVar[str]
    stochastic: ClassVar[bool]
    exact: ClassVar[bool]
    deterministic: ClassVar[bool]
    params_type: ClassVar[type[Any]]

    def __call__(
        self,
        problem: SequenceProblem,
        params: Any = None,
        rng: np.random.Generator | None = None,
    ) -> SequenceResult: ...


def path_length(dist: np.ndarray, order: Sequence[int] | np.ndarray, closed: bool) -> float:
    """Sum of the legs along ``order``, plus the leg back to ``order[0]`` when ``closed``."""
    from weldpath.sequencing.length import route_length

    o = np.ascontiguousarray(order, dtype=np.int64).reshape(-1)
    return float(route_length(np.ascontiguousarray(dist, dtype=np.float64), o, bool(closed)))


def missing_legs(problem: SequenceProblem, order: Sequence[int]) -> list[tuple[str, str]]:
    """The legs of ``order`` that have no path (``inf``), as id pairs."""
    o = list(order)
    legs = list(itertools.pairwise(o))
    if problem.closed and len(o) > 1:
        legs.append((o[-1], o[0]))
    return [(problem.ids[a], problem.ids[b]) for a, b in legs if math.isinf(problem.dist[a, b])]


def with_home(
    problem: SequenceProblem, home_dist: np.ndarray | Sequence[float], home_id: str = "__home__"
) -> SequenceProblem:
    """Add a robot home node (index n) that the route starts from and returns to.

    ``home_dist[i]`` is the leg length between home and joint ``i``. The result is closed with
    ``start = n``; use :func:`strip_node` to get the joint order back.
    """
    if problem.start is not None or problem.closed:
        raise ParameterError("with_home expects an open problem without a fixed start")
    h = np.asarray(home_dist, dtype=np.float64).reshape(-1)
    n = problem.n
    if h.shape != (n,):
        raise ParameterError(f"home_dist must have {n} entries, got {h.shape[0]}")
    if home_id in problem.ids:
        raise ParameterError(f"home id {home_id!r} clashes with a joint id")
    d = np.zeros((n + 1, n + 1))
    d[:n, :n] = problem.dist
    d[n, :n] = h
    d[:n, n] = h
    return SequenceProblem(d, (*problem.ids, home_id), start=n, closed=True)


def strip_node(order: Sequence[int], node: int) -> tuple[int, ...]:
    """The cyclic ``order`` read from just after ``node`` round to just before it.

    For a home tour ``home -> a -> b -> home`` this returns ``(a, b)``; node indices below the
    home index are unchanged, so they index the original problem.
    """
    o = list(order)
    if node not in o:
        raise ParameterError(f"node {node} is not in the order")
    k = o.index(node)
    return tuple(o[k + 1 :] + o[:k])


def penalised(dist: np.ndarray) -> tuple[np.ndarray, float]:
    """Copy of ``dist`` with ``inf`` replaced by a penalty ``P`` (returned too).

    ``P`` exceeds the sum of any n finite legs, so an order with fewer missing legs is always
    cheaper: minimising the penalised length minimises the missing legs first, then the length.
    """
    d = np.array(dist, dtype=np.float64, copy=True)
    inf = np.isinf(d)
    finite_max = float(d[~inf].max()) if (~inf).any() else 0.0
    p = (d.shape[0] + 1) * max(finite_max, 1.0) + 1.0
    d[inf] = p
    return d, p


def canonical_order(problem: SequenceProblem, order: Sequence[int]) -> tuple[int, ...]:
    """One representative of the orders with the same legs, so results compare cleanly.

    Closed: rotated to the start (or node 0); open with free ends and closed: read in the
    direction that puts the smaller neighbour / end first.
    """
    o = [int(i) for i in order]
    if problem.closed:
        first = problem.start if problem.start is not None else 0
        k = o.index(first)
        o = o[k:] + o[:k]
        if len(o) > 2 and o[-1] < o[1]:
            o = [o[0], *o[:0:-1]]
    elif problem.start is None and o[-1] < o[0]:
        o.reverse()
    return tuple(o)


def make_result(
    problem: SequenceProblem,
    order: Sequence[int] | np.ndarray,
    *,
    sequencer: str,
    time_s: float,
    iterations: int = 0,
    history: Sequence[float] = (),
    optimal: bool = False,
    stats: dict[str, float | int | str] | None = None,
) -> SequenceResult:
    """Check ``order`` against the problem, canonicalise it and package a result."""
    o = [int(i) for i in np.asarray(order).reshape(-1)]
    n = problem.n
    if sorted(o) != list(range(n)):
        raise AssertionError(f"{sequencer} returned a non-permutation of range({n})")
    if problem.start is not None and not problem.closed and o[0] != problem.start:
        if o[-1] == problem.start:
            o.reverse()
        else:
            raise AssertionError(f"{sequencer} did not start at node {problem.start}")
    order_t = canonical_order(problem, o)
    st: dict[str, float | int | str] = dict(stats or {})
    st["missing_legs"] = len(missing_legs(problem, order_t))
    length = path_length(problem.dist, order_t, problem.closed)
    return SequenceResult(
        order=order_t,
        length=length,
        time_s=float(time_s),
        iterations=int(iterations),
        history=tuple(float(h) for h in history),
        optimal=bool(optimal),
        sequencer=sequencer,
        stats=st,
    )


def real_length(value: float, penalty: float) -> float:
    """A penalised length back in real units: ``inf`` if it includes a penalty leg."""
    return math.inf if value >= penalty else float(value)
