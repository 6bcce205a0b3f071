"""RRT-Connect in joint space, with a shortcut pass (issue 16, joint-space legs).

The planner of Kuffner and LaValle (2000), "RRT-Connect: an efficient approach to single-query
path planning": two trees, one from each end; each iteration extends one tree by one step
towards a random joint vector (or, with probability ``goal_bias``, towards the other tree's
root) and then grows the other tree greedily towards the new node, step by step, until it
reaches it (a path) or is blocked; then the trees swap roles. The metric is the Euclidean
distance of joint vectors in radians; a step is at most ``step`` rad long.

The planner never looks at geometry: it asks a :class:`Validity` whether joint vectors are
valid and whether the straight joint segment between two is (the arm's collision scene, or
a toy obstacle in tests). Joint limits are a box: samples are drawn inside it, and a segment
between two points inside a box stays inside it.

The shortcut pass (:func:`shortcut`) first tries up to ``shortcut_iterations`` random
shortcuts, the longest detour first: each attempt draws :data:`DRAWS` pairs of random points
on the path (by arc length) and tries the pair whose arc between them is longest against their
straight distance (the most a shortcut there can gain), joined straight when that segment is
valid. It stops early after ``shortcut_patience`` attempts in a row that gained nothing (the
gain per check has fallen). Then a final greedy pass joins each kept vertex to a far later
vertex it sees: the last vertex first, then galloping (2, 4, 8, ... vertices on) and bisecting
between the last seen and the first blocked one, so a path of k vertices costs about
``2 log2 k`` checks per kept vertex, not k. A shortcut replaces a part of the path by the
straight segment between its ends, so it never lengthens the path (triangle inequality), and
only segments the validity accepted are added.

**Budgets are counts, deterministic under the seed**: the search at most ``iterations``
extend-connect iterations, the shortcut pass at most ``shortcut_checks`` segment checks (the
random attempts and the greedy pass together; when they run out the rest of the path is kept
as it is, valid already). Randomness only from the ``numpy.random.Generator`` passed in, so
the same seed gives the same path on any machine. A wall-time limit (``time_s``) is applied
only when one is given (default none); when it stops a search or a shortcut pass, the result
depends on the machine's speed.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from weldpath.errors import ParameterError
from weldpath.util.builder import check_types

log = logging.getLogger(__name__)

#: the name other stages pick this planner by (:data:`weldpath.robot.motion.JOINT_PLANNERS`)
NAME = "rrt-connect"
#: random point pairs drawn per shortcut attempt; the one with the longest detour is tried
DRAWS = 4


class Validity(Protocol):
    """What a joint-space planner asks: are these joint vectors, and this straight segment,
    valid (inside the joint limits and collision-free)? Joint vectors are radians."""

    def valid(self, qs: np.ndarray) -> np.ndarray:
        """(N,) bool for joint vectors ``qs`` (N, 6)."""
        ...

    def valid_segment(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        """The whole straight segment ``q0 -> q1`` (both ends included) is valid."""
        ...


@dataclass(frozen=True)
class RRTParams:
    """RRT-Connect's budget and steps.

    Attributes
    ----------
    step
        Longest tree edge, rad (default 0.1 rad, 5.7 degrees: about 250 mm at the flange of a
        2.5 m arm, so the trees turn around obstacles of a car body's size; weldpath's choice).
    goal_bias
        Probability that a sample is the other tree's root (default 0.05, as OMPL's
        RRTConnect does not bias and RRT commonly uses 0.05).
    iterations
        Most extend-connect iterations (default 1500: the count that bounds a search that finds
        nothing; on the biw car body such a leg costs about 35 ms per iteration on a loaded
        2-core machine, 50 s in all; the toy narrow hole of tests/robot/test_motion.py is
        threaded within it by 13 of 20 seeds, 14 with 4000; the arm's legs need tens).
    time_s
        Most seconds of the whole query, search and shortcut pass (default ``None``: no wall
        time limit, the counts bound it; see the module docstring on determinism).
    shortcut_iterations
        Most random shortcuts tried after a path is found (default 100), before the final
        pass.
    shortcut_checks
        Most segment checks of the whole shortcut pass, random attempts and greedy pass
        together (default 100: on the arm a check of a long shortcut costs up to a few hundred
        0.5 degree samples; weldpath's choice, measured on the arm tests' flange with the
        C-gun, 3 legs joined by RRT-Connect: 17.9 s of motion against 18.5 s after the
        earlier unbounded pass, in 9.5 s of RRT instead of 414 s).
    shortcut_patience
        Random attempts in a row without a gain after which the random part stops
        (default 15).
    restart
        Iterations after which both trees are dropped and grown again from their roots, with
        the same random stream (default 2000; ``None``: never). RRT's search times in narrow
        passages are heavy-tailed, and restarts cut the tail (Wedge and Branicky 2008, "On
        heavy-tailed runtimes and restarts in rapidly-exploring random trees"). Measured on
        the narrow-hole toy of ``benchmarks/bench_arm_legs.py`` with a 10 s budget: 17 of 20
        seeds without restarts (the other three still searching after 27,000-33,000
        iterations), 20 of 20 with a restart every 2,000, the slowest in 0.8 s. The arm's
        legs (1,500 iterations) never reach it.
    """

    step: float = 0.1
    goal_bias: float = 0.05
    iterations: int = 1500
    time_s: float | None = None
    shortcut_iterations: int = 100
    shortcut_checks: int = 100
    shortcut_patience: int = 15
    restart: int | None = 2000

    def __post_init__(self) -> None:
        check_types(self)
        if self.restart is not None and self.restart < 1:
            raise ParameterError(f"rrt restart must be >= 1 (or unset), got {self.restart}")
        if not 0 < self.step <= math.pi:
            raise ParameterError(f"rrt step must be in (0, pi] rad, got {self.step}")
        if not 0 <= self.goal_bias <= 1:
            raise ParameterError(f"rrt goal_bias must be in [0, 1], got {self.goal_bias}")
        if self.iterations < 1:
            raise ParameterError(f"rrt iterations must be >= 1, got {self.iterations}")
        if self.time_s is not None and not self.time_s > 0:
            raise ParameterError(f"rrt time_s must be > 0 (or unset), got {self.time_s}")
        for name in ("shortcut_iterations", "shortcut_checks", "shortcut_patience"):
            if getattr(self, name) < 0:
                raise ParameterError(f"rrt {name} must be >= 0, got {getattr(self, name)}")


@dataclass(frozen=True, eq=False)
class RRTResult:
    """One RRT-Connect query.

    Attributes
    ----------
    path
        (k, n) joint vectors from start to goal (both included), rad, after the shortcut
        pass; ``(0, n)`` when no path was found.
    success
        A path was found.
    iterations
        Extend-connect iterations used.
    seconds
        Wall time of the search and the shortcut pass.
    nodes
        Nodes in both trees when the search ended.
    raw_length, length
        Joint-space length (rad) of the path as the trees gave it, and after the shortcuts
        (``nan`` without a path).
    checks
        Segment checks of the search.
    shortcut_checks
        Segment checks of the shortcut pass.
    """

    path: np.ndarray
    success: bool
    iterations: int
    seconds: float
    nodes: int
    raw_length: float
    length: float
    checks: int = 0
    shortcut_checks: int = 0

    @property
    def shortcut_gain(self) -> float:
        """Fraction of the raw length the shortcut pass removed (0 without a path)."""
        if not self.success or not self.raw_length > 0:
            return 0.0
        return 1.0 - self.length / self.raw_length


def path_length(path: np.ndarray) -> float:
    """Joint-space length of a polyline (k, n), rad."""
    p = np.asarray(path, dtype=np.float64)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


class _Tree:
    """Nodes (grown in place) and their parents."""

    def __init__(self, root: np.ndarray, capacity: int) -> None:
        self.q = np.empty((capacity, len(root)))
        self.parent = np.empty(capacity, dtype=np.int64)
        self.q[0], self.parent[0], self.n = root, -1, 1

    def nearest(self, x: np.ndarray) -> int:
        d = self.q[: self.n] - x
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))

    def add(self, x: np.ndarray, parent: int) -> int:
        if self.n == len(self.q):
            self.q = np.concatenate([self.q, np.empty_like(self.q)])
            self.parent = np.concatenate([self.parent, np.empty_like(self.parent)])
        self.q[self.n], self.parent[self.n] = x, parent
        self.n += 1
        return self.n - 1

    def branch(self, i: int) -> np.ndarray:
        """Root -> node ``i``."""
        out = []
        while i >= 0:
            out.append(self.q[i])
            i = int(self.parent[i])
        return np.array(out[::-1])


def _steer(a: np.ndarray, b: np.ndarray, step: float) -> tuple[np.ndarray, bool]:
    """At most ``step`` from ``a`` towards ``b``; whether ``b`` itself was reached."""
    d = b - a
    n = float(np.linalg.norm(d))
    if n <= step:
        return b.copy(), True
    return a + d * (step / n), False


class _Counted:
    """A :class:`Validity` that counts its segment checks (the budget's unit)."""

    def __init__(self, validity: Validity) -> None:
        self.validity, self.segments = validity, 0

    def valid(self, qs: np.ndarray) -> np.ndarray:
        return self.validity.valid(qs)

    def valid_segment(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        self.segments += 1
        return self.validity.valid_segment(q0, q1)


def rrt_connect(
    start: np.ndarray,
    goal: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    validity: Validity,
    rng: np.random.Generator,
    params: RRTParams | None = None,
) -> RRTResult:
    """A valid joint path ``start -> goal`` inside the box ``lower..upper`` (module
    docstring), shortcut. Both ends must be valid (else no path, at once)."""
    p = params or RRTParams()
    t0 = time.perf_counter()
    deadline = math.inf if p.time_s is None else t0 + p.time_s
    a0 = np.asarray(start, dtype=np.float64).reshape(-1)
    b0 = np.asarray(goal, dtype=np.float64).reshape(-1)
    lo = np.asarray(lower, dtype=np.float64).reshape(-1)
    hi = np.asarray(upper, dtype=np.float64).reshape(-1)
    dim = len(a0)
    empty = np.empty((0, dim))
    v = _Counted(validity)

    def fail(it: int, nodes: int) -> RRTResult:
        return RRTResult(
            empty, False, it, time.perf_counter() - t0, nodes, math.nan, math.nan, v.segments
        )

    inside = bool(np.all((a0 >= lo) & (a0 <= hi)) and np.all((b0 >= lo) & (b0 <= hi)))
    if not inside or not np.all(v.valid(np.array([a0, b0]))):
        return fail(0, 0)
    if v.valid_segment(a0, b0):
        raw = np.array([a0, b0])
        length = path_length(raw)
        return RRTResult(raw, True, 0, time.perf_counter() - t0, 2, length, length, v.segments)
    trees = [_Tree(a0, 1024), _Tree(b0, 1024)]
    from_start = trees[0]
    found: np.ndarray | None = None
    it = 0
    while it < p.iterations and time.perf_counter() < deadline:
        if p.restart is not None and it and it % p.restart == 0:  # (the tail: p.restart)
            log.debug("rrt-connect: restart after %d iterations", it)
            trees = [_Tree(a0, 1024), _Tree(b0, 1024)]
            from_start = trees[0]
        it += 1
        grow, other = trees[0], trees[1]
        target = other.q[0] if rng.random() < p.goal_bias else rng.uniform(lo, hi)
        near = grow.nearest(target)
        new, _ = _steer(grow.q[near], target, p.step)
        if not v.valid_segment(grow.q[near], new):
            trees.reverse()
            continue
        i_new = grow.add(new, near)
        # connect: the other tree steps towards the new node until it gets there or is blocked
        j = other.nearest(new)
        while True:
            nxt, reached = _steer(other.q[j], new, p.step)
            if not v.valid_segment(other.q[j], nxt):
                break
            j = other.add(nxt, j)
            if reached:
                # grow's root -> new -> other's root; start first
                joined = np.vstack([grow.branch(i_new), other.branch(j)[::-1][1:]])
                found = joined if grow is from_start else joined[::-1].copy()
                break
        if found is not None:
            break
        trees.reverse()
    nodes = trees[0].n + trees[1].n
    if found is None:
        log.debug("rrt-connect: no path in %d iterations (%d nodes)", it, nodes)
        return fail(it, nodes)
    searched = v.segments
    raw_length = path_length(found)
    path = shortcut(
        found,
        v,
        rng,
        p.shortcut_iterations,
        checks=p.shortcut_checks,
        patience=p.shortcut_patience,
        deadline=deadline,
    )
    seconds = time.perf_counter() - t0
    return RRTResult(
        path,
        True,
        it,
        seconds,
        nodes,
        raw_length,
        path_length(path),
        searched,
        v.segments - searched,
    )


def _point_at(path: np.ndarray, cum: np.ndarray, s: float) -> tuple[int, np.ndarray]:
    """The segment index and point at arc length ``s`` of ``path`` (``cum``: cumulative)."""
    i = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(path) - 2))
    seg = cum[i + 1] - cum[i]
    f = 0.0 if seg <= 0 else (s - cum[i]) / seg
    return i, path[i] + f * (path[i + 1] - path[i])


class _Budget:
    """Segment checks left (``None``: unbounded) and an optional wall-clock deadline."""

    def __init__(self, checks: int | None, deadline: float) -> None:
        self.left = math.inf if checks is None else checks
        self.deadline = deadline

    def take(self) -> bool:
        """One check may be spent (and is counted)."""
        if self.left <= 0 or (self.deadline < math.inf and time.perf_counter() >= self.deadline):
            return False
        self.left -= 1
        return True


def shortcut(
    path: np.ndarray,
    validity: Validity,
    rng: np.random.Generator,
    iterations: int = 100,
    *,
    checks: int | None = None,
    patience: int | None = None,
    deadline: float = math.inf,
) -> np.ndarray:
    """``path`` (k, n) with random shortcuts, the longest detour first, and a final greedy
    pass (module docstring): never longer, every new segment accepted by ``validity``, the
    ends kept. ``checks``: most segment checks of the whole pass; ``patience``: attempts in a
    row without a gain that end the random part (``None``: no such limit); ``deadline``: a
    ``time.perf_counter`` time after which no more checks are made."""
    budget = _Budget(checks, deadline)
    pts = np.asarray(path, dtype=np.float64).copy()
    stall = 0
    for _ in range(iterations):
        if len(pts) < 3 or (patience is not None and stall >= patience):
            break
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        if cum[-1] <= 0:
            break
        best: tuple[float, int, int, np.ndarray, np.ndarray] | None = None
        for s0, s1 in np.sort(rng.uniform(0.0, cum[-1], (DRAWS, 2)), axis=1):
            i, x0 = _point_at(pts, cum, float(s0))
            j, x1 = _point_at(pts, cum, float(s1))
            if j <= i:  # (both on one segment: already straight)
                continue
            detour = float(s1 - s0) - float(np.linalg.norm(x1 - x0))
            if best is None or detour > best[0]:
                best = (detour, i, j, x0, x1)
        if best is None or not best[0] > 1e-12:
            stall += 1
            continue
        _, i, j, x0, x1 = best
        if not budget.take():
            return pts
        if not validity.valid_segment(x0, x1):
            stall += 1
            continue
        stall = 0
        pts = np.vstack([pts[: i + 1], x0, x1, pts[j + 1 :]])
        pts = _drop_repeats(pts)
    return greedy_pass(pts, validity, budget)


def greedy_pass(path: np.ndarray, validity: Validity, budget: _Budget | None = None) -> np.ndarray:
    """Keep the first vertex, then repeatedly a far later vertex joined straight to the last
    kept one: the last vertex if it is seen, else galloping (2, 4, 8, ... on) while seen and
    bisecting between the last seen and the first blocked (module docstring); never longer
    than ``path``. With ``budget`` spent, the remaining vertices are kept as they are."""
    pts = np.asarray(path, dtype=np.float64)
    if len(pts) < 3:
        return pts.copy()
    b = budget or _Budget(None, math.inf)
    last = len(pts) - 1

    def sees(i: int, j: int) -> bool | None:
        if not b.take():
            return None
        return validity.valid_segment(pts[i], pts[j])

    keep = [0]
    i = 0
    while i < last:
        if i + 1 == last:
            keep.append(last)
            break
        seen = sees(i, last)
        if seen is None:
            keep.extend(range(i + 1, last + 1))
            break
        if seen:
            keep.append(last)
            break
        good, bad, gap = i + 1, last, 2  # i sees i + 1 (a segment of the path)
        spent = False
        while i + gap < bad:
            seen = sees(i, i + gap)
            if seen is None:
                spent = True
                break
            if not seen:
                bad = i + gap
                break
            good, gap = i + gap, 2 * gap
        while not spent and bad - good > 1:
            mid = (good + bad) // 2
            seen = sees(i, mid)
            if seen is None:
                spent = True
            elif seen:
                good = mid
            else:
                bad = mid
        keep.append(good)
        i = good
    return pts[keep].copy()


def _drop_repeats(pts: np.ndarray) -> np.ndarray:
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-12])
    keep[-1] = True
    return pts[keep]
