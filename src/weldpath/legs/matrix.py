"""The leg type and the leg matrix: what is known of the path between every pair of joints.

This is the cost matrix of the paper's equation (1): ``L[i, j]`` is the shortest safe path the
local planner finds between joints ``i`` and ``j`` (equation 2). Legs are symmetric, so each
unordered pair is planned once and reversed for the other direction.

For a pair the matrix holds one of four states:

* **planned** (``exact``): ``dist`` is the planned length (``inf``: no collision-free path);
* **capped**: the planner's search budget ran out; ``dist`` keeps the straight-line lower
  bound and the pair is not planned again;
* **unplanned** (lazy mode): ``dist`` is the straight-line distance, a valid lower bound, and
  ``estimate`` (when set) a collision-aware estimate from the coarse level
  (:mod:`weldpath.legs.estimate`) that guides the sequencer but bounds nothing.

A planned pair may also be **avoided** (``avoid``): a later stage could not prove its leg
(the whole gun along it), so sequencers see ``inf`` there while ``dist`` keeps the planned
length.

``dist`` is therefore always a lower bound of what the leg would cost, and is what plan bounds
are computed on; :meth:`LegMatrix.sequencing_matrix` is what sequencers see.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.distance import cdist

# (the records live in the plan model; imported from here too)
from weldpath.model.statistics import LegRound as LegRound
from weldpath.model.statistics import LegStats as LegStats

Pair = tuple[int, int]

#: How a leg was found.
SOURCES: tuple[str, ...] = ("straight", "planner", "none", "capped")


@dataclass(frozen=True)
class PlannedLeg:
    """One planned leg from ``a`` to ``b`` (its canonical direction); what the cache keeps.

    ``source``: "straight" (the straight segment keeps the clearance), "planner", "none" (no
    collision-free path) or "capped" (the search budget ran out before a path was found).
    """

    length: float  #: mm; inf when no path was found
    waypoints: np.ndarray  #: (k, 3) from a to b inclusive; (0, 3) without a path
    source: str
    iterations: int = 0
    planning_s: float = 0.0  #: s the planner took (0 for a straight or cached leg)

    @property
    def found(self) -> bool:
        return math.isfinite(self.length)


@dataclass
class LegMatrix:
    """Leg lengths and paths between ``points`` (n, 3), indexed like ``ids`` (see the module
    docstring for the states of a pair).

    ``paths`` holds the waypoints of planned pairs ``i < j``, from ``i`` to ``j``, and
    ``sources`` how each planned leg was found.
    """

    ids: tuple[str, ...]
    points: np.ndarray
    dist: np.ndarray
    exact: np.ndarray
    paths: dict[Pair, np.ndarray] = field(default_factory=dict)
    sources: dict[Pair, str] = field(default_factory=dict)
    stats: LegStats = field(default_factory=LegStats)
    estimate: np.ndarray | None = None  #: (n, n) collision-aware guide for unplanned pairs
    capped: set[Pair] = field(default_factory=set)
    #: one entry per planning call (lazy mode: per round)
    rounds: list[LegRound] = field(default_factory=list)
    #: planned pairs a later stage could not prove (a leg not proven clear for the whole gun):
    #: the sequencer must not use them again, while bounds still count their planned length
    #: (a lower bound of any leg between them)
    avoid: set[Pair] = field(default_factory=set)

    @property
    def n(self) -> int:
        return len(self.ids)

    def path(self, i: int, j: int) -> np.ndarray:
        """(k, 3) waypoints from point ``i`` to point ``j``."""
        if i == j:
            return self.points[i][None, :].copy()
        pts = self.paths.get((min(i, j), max(i, j)))
        if pts is None:  # straight legs of a plan without mesh are not stored
            if not (self.exact[i, j] and math.isfinite(self.dist[i, j])):
                raise KeyError(f"leg {self.ids[i]}-{self.ids[j]} has no path")
            return np.stack([self.points[i], self.points[j]])
        return pts if i < j else pts[::-1].copy()

    def source(self, i: int, j: int) -> str:
        """How the leg between ``i`` and ``j`` was found ("" if not planned)."""
        default = "straight" if self.exact[i, j] and (i, j) not in self.paths else ""
        return self.sources.get((min(i, j), max(i, j)), default)

    def missing_pairs(self) -> list[tuple[str, str]]:
        """Planned pairs with no collision-free path, then capped pairs, as id pairs."""
        i, j = np.nonzero(np.triu(self.exact & np.isinf(self.dist), 1))
        out = [(self.ids[a], self.ids[b]) for a, b in zip(i, j)]
        return out + [(self.ids[a], self.ids[b]) for a, b in sorted(self.capped)]

    def unplanned(self, pairs: Iterable[Pair]) -> list[Pair]:
        """Those of ``pairs`` not planned yet (as ``i < j``; capped pairs count as planned)."""
        out = {(min(a, b), max(a, b)) for a, b in pairs if a != b}
        return sorted(p for p in out if not self.exact[p] and p not in self.capped)

    def set_leg(self, i: int, j: int, leg: PlannedLeg, forward: bool) -> None:
        """Record ``leg`` for the pair ``i < j``; ``forward``: its waypoints run from ``i``."""
        self.sources[(i, j)] = leg.source
        if leg.source == "capped":
            self.capped.add((i, j))
            return
        self.dist[i, j] = self.dist[j, i] = leg.length
        self.exact[i, j] = self.exact[j, i] = True
        if leg.found:
            self.paths[(i, j)] = leg.waypoints if forward else leg.waypoints[::-1].copy()

    def subset(self, keep: Sequence[int]) -> LegMatrix:
        """The leg matrix between the points ``keep`` (increasing indices), re-indexed."""
        new = {old: k for k, old in enumerate(keep)}
        sel = np.ix_(list(keep), list(keep))

        def moved(d: dict) -> dict:
            return {(new[a], new[b]): v for (a, b), v in d.items() if a in new and b in new}

        return LegMatrix(
            tuple(self.ids[i] for i in keep),
            self.points[list(keep)].copy(),
            self.dist[sel].copy(),
            self.exact[sel].copy(),
            moved(self.paths),
            moved(self.sources),
            dataclasses.replace(self.stats),
            None if self.estimate is None else self.estimate[sel].copy(),
            {(new[a], new[b]) for a, b in self.capped if a in new and b in new},
            list(self.rounds),
            {(new[a], new[b]) for a, b in self.avoid if a in new and b in new},
        )

    def sequencing_matrix(self, lower_bounds: bool, planned_only: bool = False) -> np.ndarray:
        """The (n, n) matrix a sequencer works on: planned lengths, ``inf`` for capped and
        avoided pairs, and for unplanned pairs the straight-line lower bound (``lower_bounds``:
        a sequencer that proves optimality needs them) or else the collision-aware estimate,
        or ``inf`` (``planned_only``: the order may only use planned legs)."""
        d = self.dist.copy()
        if planned_only:
            np.copyto(d, np.inf, where=~self.exact)
        elif not lower_bounds and self.estimate is not None:
            guess = np.maximum(d, self.estimate)
            np.copyto(d, guess, where=~self.exact)
        for a, b in self.capped | self.avoid:
            d[a, b] = d[b, a] = math.inf
        return d


def straight_matrix(points: np.ndarray, ids: Sequence[str]) -> LegMatrix:
    """Straight-line lengths between ``points`` (n, 3), nothing planned yet (all lower bounds)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d = cdist(pts, pts)  # (no (n, n, 3) temporary: 360 MB at 4,000 joints)
    n = len(pts)
    return LegMatrix(tuple(ids), pts, d, np.eye(n, dtype=bool))
