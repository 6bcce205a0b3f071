"""The default planner against the exact continuous optimum keeping the clearance.

A tall prism (closed box mesh) stands between start and goal at the same height; the shortest
path keeping distance r from it runs in that plane, tangent - arc - tangent round the prism
offset by r (Minkowski sum with a disc). Computed exactly in :func:`shortest_around_prism` and
cross-checked against the convex hull of the finely sampled offset shape.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.local.scenes import (
    assert_path_keeps_rule,
    hull_shortest,
    params_with,
    pillar_env,
    shortest_around_prism,
)

from weldpath.local import DEFAULT_PLANNER, PLANNERS, plan_path

SQUARE = np.array([[-20.0, -20.0], [20.0, -20.0], [20.0, 20.0], [-20.0, 20.0]])


def pillar_polygon(angle_deg: float, offset: tuple[float, float]) -> np.ndarray:
    c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    return SQUARE @ np.array([[c, s], [-s, c]]) + np.array(offset)


def test_exact_optimum_matches_the_hull_oracle() -> None:
    poly = pillar_polygon(30.0, (1.3, -0.4))
    for s, g in (
        ((-60.0, 5.0), (60.0, -5.0)),
        ((-50.0, -40.0), (45.0, 30.0)),
        ((-55.0, 0.0), (40.0, 35.0)),
    ):
        s2, g2 = np.array(s), np.array(g)
        exact = shortest_around_prism(poly, 5.0, s2, g2)
        assert exact > np.linalg.norm(g2 - s2) + 1.0  # really forced round
        assert exact == pytest.approx(hull_shortest(poly, 5.0, s2, g2), abs=1e-5)
    # a clear line is its own optimum
    assert shortest_around_prism(
        poly, 5.0, np.array([-60.0, 50.0]), np.array([60.0, 50.0])
    ) == pytest.approx(120.0)


@pytest.mark.parametrize(
    "angle, offset",
    [
        (0.0, (0.0, 0.0)),
        (10.0, (2.0, -3.0)),
        (30.0, (1.3, -0.4)),
        (45.0, (1.7, 3.1)),
        (63.0, (0.3, 1.2)),
    ],
)
def test_default_planner_within_one_percent_of_the_optimum(angle: float, offset: tuple) -> None:
    env = pillar_env(angle_deg=angle, offset=offset)
    a, b = env.virtual[0].position, env.virtual[1].position
    assert a[2] == b[2]
    optimum = shortest_around_prism(pillar_polygon(angle, offset), env.clearance, a[:2], b[:2])
    res = plan_path(env, a, b, DEFAULT_PLANNER)
    assert res.found
    assert_path_keeps_rule(env, res.waypoints)
    # never below the optimum (that would mean a clearance violation), within 1 % above
    assert optimum - 1e-6 <= res.length <= 1.01 * optimum
    # every planner keeps the clearance, so none can beat the optimum either
    for name in PLANNERS:
        other = plan_path(env, a, b, name, params_with(name, iterations=3, ants=5))
        if other.found:
            assert other.length >= optimum - 1e-6, name
