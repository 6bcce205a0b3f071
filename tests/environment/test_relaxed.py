"""The relaxed space's distances are lower bounds on every collision-free leg.

The scene: a thin plate (two triangles at z = 0) with one straight edge at x = E. Between a
point above and a point below it the true shortest path keeping clearance c wraps round the
edge's tube of radius c: in the (x, z) plane tangent + arc + tangent round the circle of
radius c about the edge, unrolled with the change in y (a geodesic on a cylinder), so its
length is known in closed form. The relaxed bound must never exceed it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from weldpath.environment import GridParams, build_grid
from weldpath.environment.relaxed import RelaxedSpace

E = 30.0  #: x of the plate's free edge
C = 5.0  #: clearance


def plate_triangles(z: float = 0.0) -> np.ndarray:
    a, b, c, d = (-150.0, -150.0), (E, -150.0), (E, 150.0), (-150.0, 150.0)
    quad = [(*a, z), (*b, z), (*c, z), (*d, z)]
    return np.array([[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]])


def around_edge(p: np.ndarray, q: np.ndarray) -> float:
    """Exact shortest free path from ``p`` (above the plate) to ``q`` (below it)."""

    def tangent(x: float, z: float) -> tuple[float, float]:
        d = math.hypot(x - E, z)
        return math.sqrt(max(d * d - C * C, 0.0)), math.acos(min(C / d, 1.0))

    tp, ap = tangent(p[0], p[2])
    tq, aq = tangent(q[0], q[2])
    phi_p = math.atan2(p[2], p[0] - E) - ap  # tangent point angles round the edge
    phi_q = math.atan2(q[2], q[0] - E) + aq
    arc = phi_p - phi_q
    flat = tp + tq + C * arc if arc > 0 else math.hypot(p[0] - q[0], p[2] - q[2])
    return math.hypot(flat, p[1] - q[1])


@pytest.fixture(scope="module", params=[0.0, 2.5, 1.3])
def space(request: pytest.FixtureRequest) -> tuple[RelaxedSpace, float]:
    """The plate on a cell-centre plane, on a cell-face plane, and in between."""
    z = float(request.param)
    tri = plate_triangles(z)
    pts = tri.reshape(-1, 3)
    grow = np.array([0.0, 0.0, 60.0])
    bounds = np.stack([pts.min(axis=0) - grow, pts.max(axis=0) + grow + [60.0, 0.0, 0.0]])
    grid = build_grid(tri, bounds, GridParams(cell=5.0, clearance=C))
    return RelaxedSpace(grid, tri), z


coord = st.floats(-40.0, 28.0)
side = st.floats(C + 0.01, 40.0)


@pytest.mark.parametrize("search", ["query", "ellipse"])
@settings(max_examples=25, deadline=None)
@given(coord, st.floats(-30, 30), side, coord, st.floats(-30, 30), side)
def test_bound_never_exceeds_the_shortest_free_path(
    space: tuple[RelaxedSpace, float],
    search: str,
    xp: float,
    yp: float,
    hp: float,
    xq: float,
    yq: float,
    hq: float,
) -> None:
    """The relaxed search and the ellipse flood (the bottleneck of ``|a x| + |x b|`` over the
    relaxed chains) are never above the true way round the plate's edge, never below the
    straight line, and both reach their goal below the cap."""
    rs, z = space
    p = np.array([xp, yp, z + hp])
    q = np.array([xq, yq, z - hq])
    true = around_edge(p - [0, 0, z], q - [0, 0, z])
    straight = float(np.linalg.norm(p - q))
    if search == "query":
        res = rs.query(p, q, target=10 * true)
        bound, done = res.bound, res.reached or res.expansions == 0
    else:
        ell = rs.ellipse(p, None, q, None, cap=2.0 * true + 20.0)
        bound, done = ell.bound, ell.settled
    assert straight - 1e-9 <= bound <= true + 1e-9
    assert done


def test_bound_separates_the_two_sides_of_the_plate(space: tuple[RelaxedSpace, float]) -> None:
    rs, z = space
    p = np.array([-30.0, 0.0, z + 6.0])
    q = np.array([-30.0, 0.0, z - 6.0])
    true = around_edge(p - [0, 0, z], q - [0, 0, z])
    res = rs.query(p, q, target=10 * true)
    assert res.reached
    # 12 mm as the crow flies, 136 mm round the edge: the bound is about half of that
    assert res.bound > 0.4 * true > 4 * np.linalg.norm(p - q)


def test_capped_search_proves_its_target(space: tuple[RelaxedSpace, float]) -> None:
    rs, z = space
    p = np.array([-30.0, 0.0, z + 6.0])
    q = np.array([-30.0, 0.0, z - 6.0])
    res = rs.query(p, q, target=40.0)
    assert not res.reached
    assert res.bound == pytest.approx(40.0)


@settings(max_examples=25, deadline=None)
@given(
    coord,
    st.floats(-30, 30),
    side,
    st.lists(st.tuples(coord, st.floats(-30, 30), side), min_size=1, max_size=4),
)
def test_escape_bounds_never_exceed_the_shortest_free_path(
    space: tuple[RelaxedSpace, float],
    xp: float,
    yp: float,
    hp: float,
    others: list[tuple[float, float, float]],
) -> None:
    """One flood from a point above the plate bounds the legs to several points below it."""
    rs, z = space
    p = np.array([xp, yp, z + hp])
    qs = np.array([[x, y, z - h] for x, y, h in others])
    true = np.array([around_edge(p - [0, 0, z], q - [0, 0, z]) for q in qs])
    res = rs.escape(p, None, qs, [None] * len(qs), cap=float(true.max()))
    straight = np.linalg.norm(qs - p, axis=1)
    assert np.all(res.bound >= straight - 1e-9)
    assert np.all(res.bound <= true + 1e-9)


def test_escape_separates_the_two_sides_of_the_plate(space: tuple[RelaxedSpace, float]) -> None:
    """12 mm apart through the plate, 136 mm round its edge: the escape bound is close to the
    way round, and far above the straight line; a capped flood proves only its cap."""
    rs, z = space
    p = np.array([-30.0, 0.0, z + 6.0])
    q = np.array([-30.0, 0.0, z - 6.0])
    true = around_edge(p - [0, 0, z], q - [0, 0, z])
    res = rs.escape(p, None, q[None], [None], cap=200.0)
    assert 0.8 * true < res.bound[0] <= true
    capped = rs.escape(p, None, q[None], [None], cap=30.0)
    assert capped.radius[0] == pytest.approx(30.0)
    assert capped.bound[0] == pytest.approx(2 * 30.0 - 12.0)


def test_ellipse_separates_the_two_sides_of_the_plate(space: tuple[RelaxedSpace, float]) -> None:
    """12 mm apart through the plate, 136 mm round its edge: the ellipse bound is close to the
    way round (closer than the escape bound's 113 mm); a capped flood proves exactly its cap
    (in half cells, rounded down)."""
    rs, z = space
    p = np.array([-30.0, 0.0, z + 6.0])
    q = np.array([-30.0, 0.0, z - 6.0])
    true = around_edge(p - [0, 0, z], q - [0, 0, z])
    res = rs.ellipse(p, None, q, None, cap=300.0)
    assert res.settled
    escape = rs.escape(p, None, q[None], [None], cap=200.0).bound[0]
    assert escape <= res.bound <= true
    assert res.bound > 0.9 * true
    capped = rs.ellipse(p, None, q, None, cap=61.0)
    assert not capped.settled
    assert capped.bound == pytest.approx(60.0)
