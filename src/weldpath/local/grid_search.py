"""One best-first grid search (Numba) with a pluggable parent rule: A* and Lazy Theta*.

* ``astar6``: A* on the paper's 6-connected grid (section 4.2, step 6: the six axis directions,
  5 mm steps); Manhattan heuristic. Exact 6-connected optimum: the best an ideal ACO can reach.
* ``astar26``: A* on the 26-connected grid without corner cutting; edge costs
  ``cell * {1, sqrt 2, sqrt 3}``; 3D octile heuristic. Exact 26-connected optimum (checked
  against the Moving AI 3D benchmark).
* ``lazy-theta``: Lazy Theta* (Nash, Koenig & Tovey, "Lazy Theta*: Any-angle path planning and
  path length analysis in 3D", AAAI 2010) on the same 26-connected grid: a node inherits its
  parent's parent optimistically and one exact line-of-sight test is paid when it is expanded;
  Euclidean heuristic. Followed by the paper's secondary optimisation (section 4.3,
  :mod:`weldpath.local.shortcut`) and corner-cutting tightening (:mod:`weldpath.local.tighten`),
  which pull the any-angle path taut round the clearance boundary. The default planner.

All three differ only in the neighbour set, the heuristic and how a neighbour's parent is chosen,
so they share one Numba kernel (:mod:`weldpath.local.grid_kernel`). Moves and line of sight
follow :mod:`weldpath.environment.motion`; results are deterministic.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from weldpath.environment import ClearanceChecker, Environment
from weldpath.environment.coarse import CoarseGraph
from weldpath.environment.motion import (
    cell_slot,
    cell_traversable,
    join_endpoint,
    memo_used,
    motion_index,
    move_memo,
    segment_acceptable_in,
    slot_dims,
    traversable_index,
)
from weldpath.errors import ParameterError
from weldpath.local.base import PathResult, PathStatus, polyline_length
from weldpath.local.grid_kernel import (
    ASTAR6,
    ASTAR26,
    FOUND,
    LAZY_THETA,
    MODE_NAMES,
    NO_PATH,
    STOPPED,
    CoarseGuide,
    Query,
    search,
    trace,
    workspace,
)
from weldpath.local.kernel_types import GridMotion
from weldpath.local.shortcut import ShortcutParams, shortcut_waypoints
from weldpath.local.tighten import TightenParams, tighten_waypoints
from weldpath.util.builder import check_types

__all__ = [
    "ASTAR6",
    "ASTAR26",
    "FOUND",
    "LAZY_THETA",
    "MODE_NAMES",
    "NO_PATH",
    "STOPPED",
    "AStarParams",
    "AnyAngleParams",
    "GridSearchResult",
    "plan_astar6",
    "plan_astar26",
    "plan_grid",
    "plan_lazy_theta",
    "search_grid",
]


@dataclass(frozen=True)
class AStarParams:
    """Parameters of ``astar6`` / ``astar26``.

    Attributes
    ----------
    shortcut
        Apply the paper's secondary optimisation (section 4.3) to the grid path (default False:
        the raw grid optimum).
    max_expansions
        Stop with status STOPPED after this many expansions (default 0: no limit; the search
        always ends, since every cell is expanded at most once).
    """

    shortcut: bool = False
    max_expansions: int = 0

    def __post_init__(self) -> None:
        check_types(self)
        if self.max_expansions < 0:
            raise ParameterError("max_expansions must be >= 0 (0 = no limit)")


@dataclass(frozen=True)
class AnyAngleParams:
    """Parameters of ``lazy-theta``.

    Attributes
    ----------
    shortcut
        Post-process the Lazy Theta* path with the secondary optimisation (paper section 4.3,
        re-sampled first and run until a pass in each direction gains nothing) and then tighten
        it by corner cutting (default True). False returns the raw Lazy Theta* path.
    max_expansions
        As in :class:`AStarParams` (default 0: no limit).
    max_passes
        Passes of the secondary optimisation at most (default 60; it stops once the length is
        unchanged, usually after 2-6).
    resample
        Re-sampling step of the secondary optimisation, in cells (default 0.5; the paper splits
        into 1-cell pieces).
    tighten_rounds
        Corner-cutting rounds of :mod:`weldpath.local.tighten` (default 4; 0 = off).
    straight_first
        Return the straight segment when it passes the segment rule (default True): it is then
        the exact optimum, found with one test instead of a search.
    weight
        Heuristic inflation of the search (default 1.1: the raw path is within 10 % of the
        search's optimum, and on the paper scene's 105 legs the final paths were as short as
        with 1.0 (0.02 % vs 0.04 % mean excess over the best variant) with half the expansions;
        1.5 flipped some legs to the wrong side of the part, +19 %).
    guided
        Guide the search by the environment's coarse level (:mod:`weldpath.environment.coarse`,
        default True): legs between unconnected regions are NO_PATH at once, and long detours
        follow the coarse corridor instead of flooding the free space (on a hollow cabin, a
        2.2 m detour out through a window: 7.6 M expansions, 63 s unguided).
    """

    shortcut: bool = True
    max_expansions: int = 0
    max_passes: int = 60
    resample: float = 0.5
    tighten_rounds: int = 4
    weight: float = 1.1
    straight_first: bool = True
    guided: bool = True

    def __post_init__(self) -> None:
        check_types(self)
        if self.max_expansions < 0:
            raise ParameterError("max_expansions must be >= 0 (0 = no limit)")
        if self.max_passes < 1:
            raise ParameterError("max_passes must be >= 1")
        if not self.resample > 0:
            raise ParameterError("resample must be a positive number of cells")
        if self.tighten_rounds < 0:
            raise ParameterError("tighten_rounds must be >= 0 (0 = off)")
        if not self.weight >= 1.0:
            raise ParameterError("weight must be >= 1")


#: Expansions of the plain search tried before a guided one (:func:`plan_grid`, ``guided``).
PROBE_EXPANSIONS = 20_000

#: A leg whose coarse distance exceeds this multiple of the straight line (plus two blocks)
#: is a detour round a sheet: it is searched guided at once, without the probe, which would
#: spend its whole budget behind the sheet (biw-closed at 300 welds: planner time 9.9 s ->
#: 7.0 s, the same route and bound).
DETOUR_RATIO = 1.3

#: The ``guide`` argument of the kernel when the search is not guided (never read).
_NO_GUIDE = CoarseGuide(
    np.zeros((1, 1, 1), dtype=np.uint8),
    np.zeros(1, dtype=np.int64),
    1,
    np.zeros(1),
    0.0,
    np.full(1, -1, dtype=np.int64),
    1.0,
    np.zeros(3),
    np.zeros((1, 3)),
)


@dataclass(frozen=True)
class GridSearchResult:
    """Raw outcome of :func:`search_grid`: ``cells`` (k, 3) int64 from start to goal (empty
    unless ``status`` is FOUND), node expansions and exact line-of-sight tests."""

    status: PathStatus
    cells: np.ndarray
    expansions: int
    los_tests: int


def coarse_guide(
    coarse: CoarseGraph, s: np.ndarray, t: np.ndarray, cell: float
) -> tuple[CoarseGuide, float]:
    """The guide of a search from cell ``s`` to cell ``t`` (both traversable and joined):
    a coarse Dijkstra from the goal's region that stops a little past the start's, and the
    coarse distance of the start's region to the goal (mm; the farthest it reached if that
    region was not settled)."""
    rs, rt = (int(r) for r in coarse.region_of(np.stack([s, t])))
    gdist, floor = coarse.distances(
        np.array([rt]), targets=np.array([rs]), slack=2.0 * coarse.block * cell
    )
    guide = CoarseGuide(
        coarse.labels,
        coarse.offsets,
        coarse.block,
        gdist,
        floor,
        coarse.next_hops(gdist),
        float(cell),
        coarse.origin,
        coarse.centroids,
    )
    d = float(gdist[rs])
    return guide, d if math.isfinite(d) else floor


def search_grid(
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    clearance: float,
    checker: ClearanceChecker,
    start_idx: ArrayLike,
    goal_idx: ArrayLike,
    mode: int,
    max_expansions: int = 0,
    weight: float = 1.0,
    coarse: CoarseGraph | None = None,
    guide: CoarseGuide | None = None,
) -> GridSearchResult:
    """Search a bare labelled grid (``flags`` (nx, ny, nz) uint8 as in ``labelling``) between
    two cell indices. ``mode`` is ASTAR6, ASTAR26 or LAZY_THETA; ``weight`` > 1 inflates the
    heuristic (the path cost is then within ``weight`` times the optimum of the search).
    Works without a mesh when ``checker`` is :func:`weldpath.environment.motion.empty_checker`.

    With ``coarse`` (the grid's :class:`~weldpath.environment.coarse.CoarseGraph`) a leg whose
    ends lie in unconnected regions is NO_PATH without a search, and the search is guided by
    the coarse distance to the goal (found by a coarse Dijkstra from the goal that stops a
    little past the start's region): the cost of a leg then follows the corridor it takes,
    not the volume of free space nearer the goal as the crow flies. ``guide``: that guide,
    if :func:`coarse_guide` made it already for these ends.
    """
    if mode not in MODE_NAMES:
        raise ParameterError(f"unknown search mode {mode}")
    if not (math.isfinite(weight) and weight >= 1.0):
        raise ParameterError(f"heuristic weight must be >= 1, got {weight}")
    flags = np.ascontiguousarray(flags, dtype=np.uint8)
    s = np.asarray(start_idx, dtype=np.int64).reshape(3)
    t = np.asarray(goal_idx, dtype=np.int64).reshape(3)
    for idx, bad in ((s, PathStatus.INVALID_START), (t, PathStatus.INVALID_GOAL)):
        if not cell_traversable(flags, int(idx[0]), int(idx[1]), int(idx[2])):
            return GridSearchResult(bad, np.empty((0, 3), dtype=np.int64), 0, 0)
    if coarse is not None:
        if not coarse.joins(s, t):
            return GridSearchResult(PathStatus.NO_PATH, np.empty((0, 3), dtype=np.int64), 0, 0)
        if guide is None:
            guide, _ = coarse_guide(coarse, s, t, cell)
    else:
        guide = _NO_GUIDE
    by, bz, slots = slot_dims(flags.shape)
    ws = workspace(slots)
    motion = GridMotion(
        flags,
        np.asarray(origin, dtype=np.float64),
        float(cell),
        float(clearance),
        motion_index(checker, clearance, cell).mesh,
        move_memo(flags, origin, cell, clearance, checker),
    )
    query = Query(
        s, t, mode, float(weight), int(max_expansions), ws.next_stamp(), coarse is not None
    )
    res = search(motion, query, ws.arrays, guide)
    ws.keep(res.work)
    ws.expansions += res.expansions
    memo_used(flags, res.memo_cells)
    if res.outcome != FOUND:
        status = PathStatus.NO_PATH if res.outcome == NO_PATH else PathStatus.STOPPED
        return GridSearchResult(
            status, np.empty((0, 3), dtype=np.int64), res.expansions, res.los_tests
        )
    sf = int(cell_slot(s[0], s[1], s[2], by, bz))
    tf = int(cell_slot(t[0], t[1], t[2], by, bz))
    path = trace(ws.arrays.state, sf, tf, by, bz)
    return GridSearchResult(PathStatus.FOUND, path, res.expansions, res.los_tests)


def plan_grid(
    env: Environment,
    start: np.ndarray,
    goal: np.ndarray,
    mode: int,
    max_expansions: int = 0,
    shortcut: ShortcutParams | None = None,
    tighten: TightenParams | None = None,
    weight: float = 1.0,
    straight_first: bool = False,
    guided: bool = False,
) -> PathResult:
    """Grid search in ``env`` between world positions ``start`` and ``goal`` (3,) mm, optionally
    followed by the secondary optimisation and tightening. ``start == goal`` gives FOUND with
    the two identical waypoints ``[start, goal]`` and length 0. With ``straight_first`` an
    acceptable straight segment between two traversable end cells is returned at once (the
    continuous optimum; only for any-angle planners)."""
    t0 = time.perf_counter()
    name = MODE_NAMES[mode]
    grid = env.grid
    a = np.asarray(start, dtype=np.float64).reshape(3)
    b = np.asarray(goal, dtype=np.float64).reshape(3)
    ia, ib = grid.world_to_index(a), grid.world_to_index(b)
    tol = 1e-9 * max(1.0, grid.cell)
    if (
        straight_first
        and traversable_index(grid, ia)
        and traversable_index(grid, ib)
        and segment_acceptable_in(env, a, b)
    ):
        pts = np.stack([a, b])
        return PathResult(
            PathStatus.FOUND,
            pts,
            polyline_length(pts),
            time.perf_counter() - t0,
            name,
            stats={"expansions": 0.0, "los_tests": 1.0, "straight": 1.0},
        )
    res = _search(env, ia, ib, mode, max_expansions, weight, guided)
    stats = {"expansions": float(res.expansions), "los_tests": float(res.los_tests)}
    if res.status is PathStatus.FOUND:  # the cells are traversable: only the joins can fail
        if join_endpoint(env, a, tol) is None:
            res = GridSearchResult(PathStatus.INVALID_START, res.cells, res.expansions, 0)
        elif join_endpoint(env, b, tol) is None:
            res = GridSearchResult(PathStatus.INVALID_GOAL, res.cells, res.expansions, 0)
    if res.status is not PathStatus.FOUND:
        return PathResult.failed(res.status, name, time.perf_counter() - t0, **stats)
    pts = grid.index_to_world(res.cells)
    if len(pts) == 1:
        pts = np.stack([pts[0], pts[0]])
    pts = _attach(pts, a, b, tol)
    stats["search_time_s"] = time.perf_counter() - t0
    if shortcut is not None:
        sc = shortcut_waypoints(pts, env.clearance, env.checker, grid.cell, shortcut)
        pts = sc.waypoints
        stats.update(sc.stats())
    if tighten is not None:
        tr = tighten_waypoints(pts, env.clearance, env.checker, tighten, grid.cell)
        pts = tr.waypoints
        stats.update(tr.stats())
    return PathResult(
        PathStatus.FOUND,
        pts,
        polyline_length(pts),
        time.perf_counter() - t0,
        name,
        iterations=res.expansions,
        stats=stats,
    )


def _search(
    env: Environment,
    ia: np.ndarray,
    ib: np.ndarray,
    mode: int,
    max_expansions: int,
    weight: float,
    guided: bool,
) -> GridSearchResult:
    """The grid search of :func:`plan_grid`. ``guided`` (with a coarse level): NO_PATH at once
    between unconnected regions; the search guided by the coarse level at once for a leg the
    coarse level calls a detour (:data:`DETOUR_RATIO`); else a plain search with a budget of
    :data:`PROBE_EXPANSIONS`, which settles local legs exactly as an unguided search does, and
    only if that runs out the guided search."""
    grid, coarse = env.grid, env.coarse
    run = functools.partial(
        search_grid,
        grid.flags,
        grid.origin,
        grid.cell,
        env.clearance,
        env.checker,
        ia,
        ib,
        mode,
        weight=weight,
    )
    if not guided or coarse is None:
        return run(max_expansions)
    if not coarse.joins(ia, ib):
        return GridSearchResult(PathStatus.NO_PATH, np.empty((0, 3), dtype=np.int64), 0, 0)
    if not (traversable_index(grid, ia) and traversable_index(grid, ib)):
        return run(max_expansions)  # (the search says which end is invalid)
    guide, ahead = coarse_guide(coarse, ia, ib, grid.cell)
    straight = float(np.linalg.norm(ia - ib)) * grid.cell
    if ahead > DETOUR_RATIO * straight + 2.0 * coarse.block * grid.cell:
        return run(max_expansions, coarse=coarse, guide=guide)  # a detour: no probe
    probe = PROBE_EXPANSIONS if max_expansions == 0 else min(PROBE_EXPANSIONS, max_expansions)
    res = run(probe)
    if res.status is not PathStatus.STOPPED or probe == max_expansions:
        return res
    guided_res = run(max_expansions, coarse=coarse, guide=guide)
    return GridSearchResult(
        guided_res.status,
        guided_res.cells,
        res.expansions + guided_res.expansions,
        res.los_tests + guided_res.los_tests,
    )


def _attach(pts: np.ndarray, a: np.ndarray, b: np.ndarray, tol: float) -> np.ndarray:
    """Make the exact start/goal the first/last waypoint (snapping onto the cell centre when
    they coincide, prepending/appending otherwise)."""
    out = [pts]
    if np.linalg.norm(pts[0] - a) <= tol:
        pts[0] = a
    else:
        out.insert(0, a[None])
    if np.linalg.norm(pts[-1] - b) <= tol:
        pts[-1] = b
    else:
        out.append(b[None])
    return np.concatenate(out) if len(out) > 1 else pts


def plan_astar6(
    env: Environment,
    start: np.ndarray,
    goal: np.ndarray,
    params: AStarParams,
    rng: np.random.Generator,
) -> PathResult:
    """A* on the 6-connected grid (paper section 4.2 step 6 move set): the exact optimum of the
    graph the paper's ACO searches."""
    return plan_grid(
        env,
        start,
        goal,
        ASTAR6,
        params.max_expansions,
        ShortcutParams() if params.shortcut else None,
    )


def plan_astar26(
    env: Environment,
    start: np.ndarray,
    goal: np.ndarray,
    params: AStarParams,
    rng: np.random.Generator,
) -> PathResult:
    """A* on the 26-connected grid without corner cutting: exact 26-connected optimum."""
    return plan_grid(
        env,
        start,
        goal,
        ASTAR26,
        params.max_expansions,
        ShortcutParams() if params.shortcut else None,
    )


def plan_lazy_theta(
    env: Environment,
    start: np.ndarray,
    goal: np.ndarray,
    params: AnyAngleParams,
    rng: np.random.Generator,
) -> PathResult:
    """Lazy Theta* with exact line of sight, the secondary optimisation (re-sampled first,
    since a Lazy Theta* path has no shortcut between its own vertices), then tightening."""
    sc = tt = None
    if params.shortcut:
        sc = ShortcutParams(
            max_passes=params.max_passes,
            step=params.resample * env.grid.cell,
            resample_first=True,
            both_directions=True,
        )
        if params.tighten_rounds > 0:
            tt = TightenParams(max_rounds=params.tighten_rounds)
    return plan_grid(
        env,
        start,
        goal,
        LAZY_THETA,
        params.max_expansions,
        sc,
        tt,
        params.weight,
        params.straight_first,
        params.guided,
    )
