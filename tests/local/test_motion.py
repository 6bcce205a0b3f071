"""The motion rule: exact segment rule, no corner cutting, NEAR moves checked exactly."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tests.local.scenes import pillar_env

from weldpath.environment import Environment
from weldpath.environment.labelling import BLOCKED, NEAR, OBSTACLE, SEALED
from weldpath.environment.motion import (
    MOVES,
    cell_moves,
    cell_slot,
    empty_checker,
    line_of_sight,
    motion_index,
    move_legal,
    move_ok,
    segment_acceptable,
    segments_acceptable,
    slot_cell,
    slot_dims,
)

HALF = np.array([20.0, 20.0, 100.0])  # the pillar's half extents
ANGLE, OFFSET = 45.0, (1.7, 3.1)  # turned and shifted so that some grid chords dip
_C, _S = np.cos(np.radians(ANGLE)), np.sin(np.radians(ANGLE))


def _ijk(v: np.ndarray) -> tuple[int, int, int]:
    """A cell index or a move as the three ints the kernels take."""
    return int(v[0]), int(v[1]), int(v[2])


def to_pillar(p: np.ndarray) -> np.ndarray:
    """World points (..., 3) in the pillar's own frame."""
    x, y = p[..., 0] - OFFSET[0], p[..., 1] - OFFSET[1]
    return np.stack([_C * x + _S * y, -_S * x + _C * y, p[..., 2]], axis=-1)


def from_pillar(p: np.ndarray) -> np.ndarray:
    x, y = p[..., 0], p[..., 1]
    return np.stack([_C * x - _S * y + OFFSET[0], _S * x + _C * y + OFFSET[1], p[..., 2]], axis=-1)


def box_distance(p: np.ndarray) -> np.ndarray:
    """Distance from points (..., 3) to the surface of the pillar (independent closed form)."""
    q = np.abs(to_pillar(p)) - HALF
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = -np.max(q, axis=-1)
    return np.where(np.all(q < 0, axis=-1), inside, outside)


@pytest.fixture(scope="module")
def env() -> Environment:
    return _pillar()


def _accept(env: Environment, a: np.ndarray, b: np.ndarray) -> bool:
    return bool(segment_acceptable(a, b, env.clearance, env.checker.mesh))


coord = st.floats(-32.0, 32.0, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(st.tuples(coord, coord, st.floats(-5, 5)), st.tuples(coord, coord, st.floats(-5, 5)))
def test_segment_rule_matches_sampled_distance(a: tuple, b: tuple) -> None:
    e = _pillar()
    pa, pb = np.array(a), np.array(b)
    n = 4001
    t = np.linspace(0.0, 1.0, n)[:, None]
    d = box_distance(pa + t * (pb - pa))
    spacing = float(np.linalg.norm(pb - pa)) / (n - 1)
    need = min(e.clearance, float(d[0]), float(d[-1]))
    low = float(d.min())  # true minimum lies in [low - spacing / 2, low]
    if abs(low - need) < spacing or low < spacing:
        return  # too close to the decision boundary for the sampled oracle
    assert _accept(e, pa, pb) == (low >= need)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(coord, coord, st.floats(-5, 5)), min_size=2, max_size=12))
def test_route_segments_decide_like_the_segment_rule(points: list) -> None:
    """route_segment_acceptable, keeping the points' distances between tests, gives the
    verdict of segment_acceptable on every pair of a route, and keeps the exact distances."""
    from weldpath.environment.clearance import point_min_dist2
    from weldpath.environment.motion import route_segment_acceptable

    e = _pillar()
    mesh = e.checker.mesh
    route = np.array(points, dtype=np.float64)
    known = np.full(len(route), np.nan)
    for i in range(len(route)):
        for j in range(len(route)):
            if i != j:
                got = route_segment_acceptable(route, i, j, known, e.clearance, mesh)
                assert got == segment_acceptable(route[i], route[j], e.clearance, mesh)
    for k in np.flatnonzero(~np.isnan(known)).tolist():
        assert known[k] == np.sqrt(point_min_dist2(route[k], mesh))


@functools.lru_cache(maxsize=1)
def _pillar() -> Environment:
    return pillar_env(angle_deg=ANGLE, offset=OFFSET)


def test_chord_dip_round_a_convex_edge_is_rejected(env: Environment) -> None:
    """Two points 5 mm from the pillar's vertical edge, 5 mm apart: the chord is 4.33 mm away."""
    corner = np.array([20.0, 20.0, 0.0])
    ang = np.radians([15.0, 75.0])
    p, q = (from_pillar(corner + 5.0 * np.array([np.cos(a), np.sin(a), 0.0])) for a in ang)
    assert np.allclose(box_distance(np.stack([p, q])), 5.0)
    assert not _accept(env, p, q)
    assert _accept(env, p, p + 2.0 * (p - from_pillar(corner)))  # moving away keeps it


def test_near_moves_that_dip_are_illegal(env: Environment) -> None:
    """Every 26-move whose chord dips below the clearance is illegal, and such moves exist."""
    g = env.grid
    mesh = env.checker.mesh
    near = np.argwhere((g.flags & NEAR) != 0)
    dips = legal_near = 0
    for idx in near:
        for d in MOVES:
            j = idx + d
            if not g.contains_index(j) or g.flags[tuple(j)] & BLOCKED:
                continue
            box = g.flags[
                min(idx[0], j[0]) : max(idx[0], j[0]) + 1,
                min(idx[1], j[1]) : max(idx[1], j[1]) + 1,
                min(idx[2], j[2]) : max(idx[2], j[2]) + 1,
            ]
            if np.any(box & BLOCKED):
                continue
            a, b = g.index_to_world(idx), g.index_to_world(j)
            dist = env.checker.segment_distance(a, b)
            legal = move_legal(g.flags, *_ijk(idx), *_ijk(d), g.origin, g.cell, env.clearance, mesh)
            if dist < env.clearance - 1e-6:
                dips += 1
                assert not legal
            else:
                legal_near += 1
                assert legal
    assert dips > 0 and legal_near > 0


def test_no_corner_cutting_on_a_bare_grid() -> None:
    flags = np.zeros((3, 3, 3), dtype=np.uint8)
    flags[1, 0, 0] = OBSTACLE
    flags[0, 2, 2] = SEALED
    mesh = empty_checker().mesh
    origin = np.zeros(3)

    def legal(i: int, j: int, k: int, di: int, dj: int, dk: int) -> bool:
        return bool(move_legal(flags, i, j, k, di, dj, dk, origin, 1.0, 0.5, mesh))

    assert not legal(0, 0, 0, 1, 1, 0)  # face diagonal past the obstacle
    assert not legal(0, 0, 0, 1, 1, 1)  # body diagonal: all six side cells must be free
    assert not legal(0, 0, 0, 1, 0, 0)  # into the obstacle
    assert legal(0, 0, 0, 0, 1, 0)
    assert legal(0, 1, 0, 1, 1, 0)  # box {0,1} x {1,2} x {0}: free
    assert not legal(0, 1, 1, 0, 1, 1)  # box holds the sealed cell (0, 2, 2)
    assert not legal(0, 2, 2, 1, 0, 0)  # from a sealed cell
    # line of sight is not a cell walk: only the end cells must be traversable
    assert line_of_sight(flags, 0, 0, 0, 2, 0, 0, origin, 1.0, 0.5, mesh)
    assert not line_of_sight(flags, 0, 0, 0, 0, 2, 2, origin, 1.0, 0.5, mesh)


def test_search_kernel_move_masks_equal_move_legal(env: Environment) -> None:
    g = env.grid
    mesh = env.checker.mesh
    flags = np.ascontiguousarray(g.flags)
    memo = np.zeros(slot_dims(flags.shape)[2], dtype=np.uint64)  # one entry per cell slot
    index = motion_index(env.checker, env.clearance, g.cell)
    every = np.uint64((1 << 26) - 1)
    rng = np.random.default_rng(3)
    trav = np.argwhere((g.flags & BLOCKED) == 0)
    near = np.argwhere((g.flags & (BLOCKED | NEAR)) == NEAR)
    cells = np.concatenate([trav[rng.choice(len(trav), 150)], near[rng.choice(len(near), 150)]])
    for idx in cells:
        mask = int(
            cell_moves(flags, memo, *_ijk(idx), every, g.origin, g.cell, env.clearance, index.mesh)
        )
        for d in range(26):
            j = idx + MOVES[d]
            expect = bool(g.contains_index(j)) and bool(
                move_legal(
                    g.flags, *_ijk(idx), *_ijk(MOVES[d]), g.origin, g.cell, env.clearance, mesh
                )
            )
            assert bool(mask & (1 << d)) == expect
            assert (
                move_ok(flags, memo, *_ijk(idx), d, g.origin, g.cell, env.clearance, index.mesh)
                == expect
            )  # the memoised answer


def test_paper_rule_segments_may_not_come_closer_than_their_ends() -> None:
    env = pillar_env(rule="paper", angle_deg=ANGLE, offset=OFFSET)
    g = env.grid
    pos = g.index_to_world(np.argwhere((g.flags & BLOCKED) == 0))
    d = env.checker.point_distance(pos)
    p = pos[np.argmin(d)]
    assert d.min() < env.clearance - 0.5  # the paper's rule leaves cells by the edges free
    local = to_pillar(p)
    edge = from_pillar(np.array([np.sign(local[0]) * 20, np.sign(local[1]) * 20, p[2]]))
    assert _accept(env, p, p + 2.0 * (p - edge))  # straight away from the edge: never closer
    assert not _accept(env, p, from_pillar(local * np.array([-1.0, -1.0, 1.0])))  # through it
    # round the vertical edge at 3 mm: both ends 3 mm away, the chord 2.6 mm
    corner = np.array([20.0, 20.0, 0.0])
    a, b = (
        from_pillar(corner + 3.0 * np.array([np.cos(t), np.sin(t), 0.0]))
        for t in np.radians([15, 75])
    )
    assert not _accept(env, a, b)
    assert _accept(env, a, from_pillar(2.0 * to_pillar(a) - corner))  # radially away: allowed


def test_segments_acceptable_vectorised() -> None:
    env = pillar_env()
    pts = np.array([[-60.0, 5.0, 0.0], [-25.0, 25.0, 0.0], [25.0, 25.0, 0.0], [60.0, -5, 0]])
    assert segments_acceptable(pts, env.clearance, env.checker).tolist() == [True] * 3
    assert segments_acceptable(pts[[0, 3]], env.clearance, env.checker).tolist() == [False]


@settings(max_examples=300, deadline=None)
@given(
    st.tuples(coord, coord, st.floats(-8, 8)),
    st.tuples(coord, coord, st.floats(-8, 8)),
    st.sampled_from(["distance", "paper"]),
)
def test_motion_index_decides_like_the_reference_rule(a: tuple, b: tuple, rule: str) -> None:
    """The fast index (buckets, stamps, bounding spheres) gives the same decision as
    :func:`segment_acceptable` on the environment's own checker."""
    e = _pillar() if rule == "distance" else _paper_pillar()
    pa, pb = np.array(a), np.array(b)
    index = motion_index(e.checker, e.clearance, e.grid.cell)
    assert segment_acceptable(pa, pb, e.clearance, index.mesh) == _accept(e, pa, pb)


@functools.lru_cache(maxsize=1)
def _paper_pillar() -> Environment:
    return pillar_env(rule="paper", angle_deg=ANGLE, offset=OFFSET)


def test_motion_index_on_grid_moves(env: Environment) -> None:
    g = env.grid
    index = motion_index(env.checker, env.clearance, g.cell)
    near = np.argwhere((g.flags & (BLOCKED | NEAR)) == NEAR)
    checked = 0
    for idx in near[::7]:
        for d in MOVES:
            a, b = g.index_to_world(idx), g.index_to_world(idx + d)
            assert segment_acceptable(a, b, env.clearance, index.mesh) == _accept(env, a, b)
            checked += 1
    assert checked > 1000
    assert motion_index(env.checker, env.clearance, g.cell) is index  # cached


@pytest.mark.parametrize("shape", [(1, 1, 1), (9, 3, 17), (16, 8, 8), (5, 23, 2)])
def test_cell_slots_are_a_bijection_onto_the_block_layout(shape: tuple[int, int, int]) -> None:
    by, bz, slots = slot_dims(shape)
    seen = set()
    for i, j, k in np.ndindex(*shape):
        s = cell_slot(i, j, k, by, bz)
        assert 0 <= s < slots and s not in seen
        seen.add(s)
        assert slot_cell(s, by, bz) == (i, j, k)
    # a block of 8 x 8 x 8 cells is one run of 512 slots
    if shape[0] >= 8 and shape[1] >= 8 and shape[2] >= 8:
        run = {cell_slot(i, j, k, by, bz) for i, j, k in np.ndindex(8, 8, 8)}
        assert max(run) - min(run) == 511
