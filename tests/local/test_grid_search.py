"""The best-first grid search: exact optima (Moving AI 3D benchmark, brute-force Dijkstra),
statuses, determinism."""

from __future__ import annotations

import functools
import itertools
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from tests.local.scenes import UP, pillar_env

from weldpath.environment import Environment, build_environment
from weldpath.environment.labelling import BLOCKED, OBSTACLE, SEALED
from weldpath.environment.motion import empty_checker, move_legal
from weldpath.errors import ParameterError
from weldpath.inputs import Joint, Workpiece
from weldpath.local import PLANNERS, PathStatus, plan_path, polyline_length
from weldpath.local.grid_search import (
    ASTAR6,
    ASTAR26,
    LAZY_THETA,
    AnyAngleParams,
    AStarParams,
    search_grid,
)

DATA = Path(__file__).resolve().parent.parent / "data" / "movingai3d"


@functools.lru_cache(maxsize=1)
def movingai() -> tuple[np.ndarray, np.ndarray]:
    """The map as a bare grid (OBSTACLE at every listed voxel) and its problems (n, 7)."""
    lines = (DATA / "Simple.3dmap").read_text().split("\n")
    kind, *shape = lines[0].split()
    assert kind == "voxel"
    flags = np.zeros(tuple(int(v) for v in shape), dtype=np.uint8)
    vox = np.array([[int(v) for v in ln.split()] for ln in lines[1:] if ln.strip()])
    flags[vox[:, 0], vox[:, 1], vox[:, 2]] = OBSTACLE
    rows = (DATA / "Simple.3dmap.3dscen").read_text().split("\n")
    assert rows[0].strip() == "version 1"
    probs = np.array([[float(v) for v in r.split()[:7]] for r in rows[2:] if r.strip()])
    return flags, probs


def test_astar26_matches_movingai_optimal_lengths() -> None:
    flags, probs = movingai()
    assert flags.shape == (105, 132, 105) and np.count_nonzero(flags) == 512
    assert len(probs) == 10_000
    checker = empty_checker()
    sample = probs[::50]  # 200 problems spread over the file (short to long)
    for row in sample:
        s, g, opt = row[:3].astype(int), row[3:6].astype(int), row[6]
        res = search_grid(flags, np.zeros(3), 1.0, 0.5, checker, s, g, ASTAR26)
        assert res.status is PathStatus.FOUND
        assert np.array_equal(res.cells[0], s) and np.array_equal(res.cells[-1], g)
        steps = np.abs(np.diff(res.cells, axis=0))
        assert steps.max() == 1
        assert polyline_length(res.cells.astype(float)) == pytest.approx(opt, abs=1e-6)


def test_movingai_any_angle_and_6_connected_bounds() -> None:
    """No reference values exist for these: the straight line is a lower bound of any-angle
    paths, the 26-connected optimum an upper bound, and 6-connected paths are never shorter."""
    flags, probs = movingai()
    checker = empty_checker()
    for row in probs[25::400]:
        s, g, opt = row[:3].astype(int), row[3:6].astype(int), row[6]
        lt = search_grid(flags, np.zeros(3), 1.0, 0.5, checker, s, g, LAZY_THETA)
        a6 = search_grid(flags, np.zeros(3), 1.0, 0.5, checker, s, g, ASTAR6)
        lt_len = polyline_length(lt.cells.astype(float))
        assert float(np.linalg.norm(g - s)) - 1e-9 <= lt_len <= opt * 1.1 + 1e-9
        assert polyline_length(a6.cells.astype(float)) >= opt - 1e-9
        assert np.all(np.abs(np.diff(a6.cells, axis=0)).sum(axis=1) == 1)


def _random_flags(rng: np.random.Generator, shape: tuple[int, int, int]) -> np.ndarray:
    flags = np.where(rng.random(shape) < 0.28, OBSTACLE, 0).astype(np.uint8)
    flags[(rng.random(shape) < 0.04) & (flags == 0)] = SEALED
    return flags


def _brute_force(flags: np.ndarray, moves: list[tuple[int, int, int]], s: tuple, g: tuple) -> float:
    """Dijkstra on the explicit move graph (independent of the search code): a move is an
    edge iff every cell of its bounding box is free."""
    nx, ny, nz = flags.shape
    free = (flags & BLOCKED) == 0
    rows, cols, w = [], [], []
    for i, j, k in itertools.product(range(nx), range(ny), range(nz)):
        if not free[i, j, k]:
            continue
        for di, dj, dk in moves:
            a, b, c = i + di, j + dj, k + dk
            if not (0 <= a < nx and 0 <= b < ny and 0 <= c < nz):
                continue
            box = free[
                min(i, a) : max(i, a) + 1, min(j, b) : max(j, b) + 1, min(k, c) : max(k, c) + 1
            ]
            if box.all():
                rows.append((i * ny + j) * nz + k)
                cols.append((a * ny + b) * nz + c)
                w.append(float(np.sqrt(di * di + dj * dj + dk * dk)))
    n = flags.size
    graph = coo_matrix((np.array(w), (np.array(rows), np.array(cols))), shape=(n, n)).tocsr()
    dist = dijkstra(graph, indices=(s[0] * ny + s[1]) * nz + s[2])
    return float(dist[(g[0] * ny + g[1]) * nz + g[2]])


MOVES26 = [
    (i, j, k) for i, j, k in itertools.product((-1, 0, 1), repeat=3) if (i, j, k) != (0, 0, 0)
]
MOVES6 = [m for m in MOVES26 if sum(map(abs, m)) == 1]


@pytest.mark.parametrize("seed", range(12))
def test_astar_equals_dijkstra_on_random_grids(seed: int) -> None:
    rng = np.random.default_rng(seed)
    shape = (7, 6, 5)
    flags = _random_flags(rng, shape)
    checker = empty_checker()
    free = np.argwhere((flags & BLOCKED) == 0)
    for _ in range(4):
        s, g = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2, replace=False))
        for mode, moves in ((ASTAR6, MOVES6), (ASTAR26, MOVES26)):
            ref = _brute_force(flags, moves, s, g)
            res = search_grid(flags, np.zeros(3), 1.0, 0.4, checker, s, g, mode)
            if np.isinf(ref):
                assert res.status is PathStatus.NO_PATH
                assert res.expansions <= flags.size
            else:
                assert res.status is PathStatus.FOUND
                assert polyline_length(res.cells.astype(float)) == pytest.approx(ref, abs=1e-9)


def _ijk(v: np.ndarray) -> tuple[int, int, int]:
    """A cell index or a move as the three ints the kernels take."""
    return int(v[0]), int(v[1]), int(v[2])


@functools.lru_cache(maxsize=1)
def _pillar() -> Environment:
    return pillar_env(angle_deg=45.0, offset=(1.7, 3.1))


def test_astar_is_optimal_under_the_exact_move_rule() -> None:
    """On a mesh scene the graph has NEAR moves decided exactly: A* equals Dijkstra over the
    edges :func:`move_legal` accepts, and every move of the path is legal."""
    env = _pillar()
    g = env.grid
    mesh = env.checker.mesh
    lo = g.world_to_index(np.array([-45.0, -45.0, -2.0]))
    hi = g.world_to_index(np.array([45.0, 45.0, 2.0])) + 1
    sub = np.ascontiguousarray(g.flags[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]])
    origin = g.index_to_world(lo)
    nx, ny, nz = sub.shape
    rows, cols, w = [], [], []
    for i, j, k in itertools.product(range(nx), range(ny), range(nz)):
        if sub[i, j, k] & BLOCKED:
            continue
        for d in MOVES26:
            a, b, c = i + d[0], j + d[1], k + d[2]
            if not (0 <= a < nx and 0 <= b < ny and 0 <= c < nz):
                continue
            if move_legal(sub, i, j, k, *d, origin, g.cell, env.clearance, mesh):
                rows.append((i * ny + j) * nz + k)
                cols.append((a * ny + b) * nz + c)
                w.append(g.cell * float(np.linalg.norm(d)))
    edges = (np.array(w), (np.array(rows), np.array(cols)))
    graph = coo_matrix(edges, shape=(sub.size, sub.size)).tocsr()
    free = np.argwhere((sub & BLOCKED) == 0)
    rng = np.random.default_rng(5)
    for _ in range(5):
        s, t = free[rng.choice(len(free), 2, replace=False)]
        ref = dijkstra(graph, indices=(s[0] * ny + s[1]) * nz + s[2])[
            (t[0] * ny + t[1]) * nz + t[2]
        ]
        res = search_grid(sub, origin, g.cell, env.clearance, env.checker, s, t, ASTAR26)
        assert res.status is PathStatus.FOUND
        length = polyline_length(res.cells.astype(float) * g.cell)
        assert length == pytest.approx(ref, abs=1e-9)
        for u, v in zip(res.cells[:-1], res.cells[1:]):
            assert move_legal(sub, *_ijk(u), *_ijk(v - u), origin, g.cell, env.clearance, mesh)


def test_statuses() -> None:
    env = _pillar()
    a, b = env.virtual[0].position, env.virtual[1].position
    inside = np.array([0.0, 0.0, 0.0])  # the pillar's core is an obstacle
    outside = env.grid.upper + 50.0
    for name in ("astar6", "astar26", "lazy-theta"):
        assert plan_path(env, inside, b, name).status is PathStatus.INVALID_START
        assert plan_path(env, a, inside, name).status is PathStatus.INVALID_GOAL
        assert plan_path(env, outside, b, name).status is PathStatus.INVALID_START
        same = plan_path(env, a, a, name)
        assert same.status is PathStatus.FOUND and same.length == 0.0
        assert same.waypoints.shape == (2, 3) and np.array_equal(same.waypoints[0], a)
        stopped = plan_path(env, a, b, name, PLANNERS[name].make_params(max_expansions=5))
        assert stopped.status is PathStatus.STOPPED and stopped.stats["expansions"] == 5


def test_enclosed_goal_gives_the_right_status_quickly(thick_block: Workpiece) -> None:
    """A goal inside a closed 60 mm block (sealed interior) is refused at once; a traversable
    goal cut off by a wall ends the search with NO_PATH after expanding the reachable cells."""
    env = build_environment(thick_block, [Joint("out", np.array([0.0, 0.0, 30.0]), UP)])
    inside = np.zeros(3)
    assert env.grid.flags[tuple(env.grid.world_to_index(inside))] & SEALED
    for name in ("astar6", "astar26", "lazy-theta"):
        res = plan_path(env, env.virtual[0].position, inside, name)
        assert res.status is PathStatus.INVALID_GOAL
        res = plan_path(env, inside, env.virtual[0].position, name)
        assert res.status is PathStatus.INVALID_START
        assert res.stats.get("expansions", 0) == 0  # refused before searching
    flags = np.zeros((9, 9, 9), dtype=np.uint8)
    flags[4] = OBSTACLE
    for mode in (ASTAR6, ASTAR26, LAZY_THETA):
        raw = search_grid(flags, np.zeros(3), 1.0, 0.4, empty_checker(), (0, 0, 0), (8, 8, 8), mode)
        assert raw.status is PathStatus.NO_PATH and raw.expansions == 4 * 81


def test_deterministic_and_independent_of_earlier_queries() -> None:
    env = _pillar()
    a, b = env.virtual[0].position, env.virtual[1].position
    free = np.argwhere((env.grid.flags & BLOCKED) == 0)
    others = env.grid.index_to_world(free[np.random.default_rng(2).choice(len(free), 6)])
    for name in ("astar6", "astar26", "lazy-theta"):
        first = plan_path(env, a, b, name)
        for p, q in zip(others[:-1], others[1:]):  # noqa: RUF007
            plan_path(env, p, q, name)  # reuse the work arrays and move memo in between
        again = plan_path(env, a, b, name, rng=np.random.default_rng(99))
        assert np.array_equal(first.waypoints, again.waypoints)
        assert first.stats["expansions"] == again.stats["expansions"]


def test_off_centre_endpoints_are_kept_exactly() -> None:
    env = _pillar()
    a = env.virtual[0].position + np.array([0.7, -0.4, 0.3])
    b = env.virtual[1].position + np.array([-1.1, 0.2, 0.0])
    for name in ("astar6", "astar26", "lazy-theta"):
        res = plan_path(env, a, b, name)
        assert res.found
        assert np.array_equal(res.waypoints[0], a) and np.array_equal(res.waypoints[-1], b)
        assert res.length == pytest.approx(polyline_length(res.waypoints))


@pytest.mark.parametrize("kw", [{"max_expansions": -1}])
def test_bad_astar_params(kw: dict) -> None:
    with pytest.raises(ParameterError):
        AStarParams(**kw)


@pytest.mark.parametrize(
    "kw", [{"weight": 0.9}, {"resample": 0.0}, {"max_passes": 0}, {"tighten_rounds": -1}]
)
def test_bad_any_angle_params(kw: dict) -> None:
    with pytest.raises(ParameterError):
        AnyAngleParams(**kw)


def test_lazy_theta_takes_a_clear_straight_line_at_once() -> None:
    env = _pillar()
    a, b = np.array([-60.0, 40.0, 0.0]), np.array([60.0, 45.0, 0.0])  # beside the pillar
    res = plan_path(env, a, b, "lazy-theta")
    assert res.found and len(res.waypoints) == 2 and res.stats["expansions"] == 0
    assert res.length == pytest.approx(float(np.linalg.norm(b - a)))
    off = plan_path(env, a, b, "lazy-theta", AnyAngleParams(straight_first=False))
    assert off.found and off.stats["expansions"] > 0
    assert off.length == pytest.approx(res.length, abs=1e-6)  # the search finds it too


def test_a_guided_detour_through_a_far_window_is_short_and_cheap() -> None:
    """A wall across the whole grid with one window 450 mm from two welds on its two sides:
    the unguided search floods the welds' side first; the guided one (at once: the coarse
    level calls the leg a detour) follows the coarse level's next hops, with a path within
    1 % of the unguided one (whose heuristic is admissible up to the weight) and every
    segment clear."""
    from weldpath.environment import EnvironmentParams, GridParams, build_environment
    from weldpath.environment.motion import segment_acceptable_in
    from weldpath.local.grid_search import PROBE_EXPANSIONS, AnyAngleParams, plan_lazy_theta

    move = trimesh.transformations.translation_matrix
    parts = [
        trimesh.creation.box(extents=(4, 520, 700), transform=move((0, -90, 0))),
        trimesh.creation.box(extents=(4, 180, 300), transform=move((0, 260, 200))),
        trimesh.creation.box(extents=(4, 180, 300), transform=move((0, 260, -200))),
    ]
    work = Workpiece.from_triangles(np.concatenate([p.triangles for p in parts]), name="wall")
    joints = [
        Joint("a", np.array([-2.0, -200.0, 0.0]), np.array([-1.0, 0, 0])),
        Joint("b", np.array([2.0, -200.0, 0.0]), np.array([1.0, 0, 0])),
    ]
    bounds = (-150, -310, -310, 150, 310, 310)
    env = build_environment(work, joints, EnvironmentParams(grid=GridParams(bounds=bounds)))
    a, b = env.virtual_positions()
    plain = plan_lazy_theta(env, a, b, AnyAngleParams(guided=False), np.random.default_rng(0))
    guided = plan_lazy_theta(env, a, b, AnyAngleParams(), np.random.default_rng(0))
    assert plain.found and guided.found
    assert plain.length > 700.0  # (through the window, not round an edge)
    assert plain.iterations > 10 * PROBE_EXPANSIONS
    assert guided.iterations < 2_000
    assert guided.length <= 1.01 * plain.length
    w = guided.waypoints
    assert all(segment_acceptable_in(env, w[i], w[i + 1]) for i in range(len(w) - 1))
