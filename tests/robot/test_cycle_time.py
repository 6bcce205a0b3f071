"""Cycle time against closed-form velocity profiles, and the blend model's properties."""

from __future__ import annotations

import importlib.util
import itertools
import math

import numpy as np
import pytest

from weldpath.errors import ParameterError
from weldpath.robot.cycle_time import polyline_time, stop_time
from weldpath.robot.params import RobotParams

ZIGZAG = np.array([[0, 0, 0], [100, 0, 0], [100, 100, 0], [200, 100, 50], [250, 0, 50]], float)


def test_triangle_profile() -> None:
    # v = 1000, a = 5000: the speed limit is reached after v²/a = 200 mm; 100 mm is a triangle
    p = RobotParams(speed=1000, accel=5000)
    assert math.isclose(stop_time(100, p), 2 * math.sqrt(100 / 5000), rel_tol=1e-12)


def test_trapezoid_profile() -> None:
    p = RobotParams(speed=1000, accel=5000)
    assert math.isclose(stop_time(1000, p), 1000 / 1000 + 1000 / 5000, rel_tol=1e-12)
    # exactly at the switch the two formulas agree
    assert math.isclose(stop_time(200, p), 2 * math.sqrt(200 / 5000), rel_tol=1e-12)
    assert math.isclose(stop_time(200, p), 200 / 1000 + 1000 / 5000, rel_tol=1e-12)


def test_jerk_profiles() -> None:
    v, a, j = 1000.0, 5000.0, 50000.0
    p = RobotParams(speed=v, accel=a, jerk=j)
    # long move: v and a reached, T = d/v + v/a + a/j
    assert math.isclose(stop_time(2000, p), 2000 / v + v / a + a / j, rel_tol=1e-9)
    # tiny move: pure jerk phases, d = 2 j (T/4)^3 -> T = 4 (d / (2 j))^(1/3)
    assert math.isclose(stop_time(0.1, p), 4 * (0.1 / (2 * j)) ** (1 / 3), rel_tol=1e-9)
    # jerk never makes a move faster
    for d in (0.1, 10, 100, 1000):
        assert stop_time(d, p) >= stop_time(d, RobotParams(speed=v, accel=a)) - 1e-12


@pytest.mark.skipif(importlib.util.find_spec("ruckig") is None, reason="ruckig not installed")
def test_ruckig_agrees_with_closed_form() -> None:
    for d in (0.05, 1, 10, 99, 250, 3000):
        closed = stop_time(d, RobotParams(jerk=40000))
        ruck = stop_time(d, RobotParams(jerk=40000, engine="ruckig"))
        assert math.isclose(closed, ruck, rel_tol=1e-6), d


@pytest.mark.parametrize("jerk", [None, 50000.0])
@pytest.mark.parametrize("blend", [0.0, 2.0, 20.0, 200.0])
def test_monotonic_in_speed_limit(jerk: float | None, blend: float) -> None:
    times = [
        polyline_time(ZIGZAG, RobotParams(speed=v, jerk=jerk, blend=blend))
        for v in (100, 300, 1000, 3000)
    ]
    assert all(t1 >= t2 - 1e-12 for t1, t2 in itertools.pairwise(times))
    assert times[0] > times[-1]


@pytest.mark.parametrize("jerk", [None, 50000.0])
def test_blend_is_never_slower_than_stopping(jerk: float | None) -> None:
    stop = polyline_time(ZIGZAG, RobotParams(jerk=jerk))
    previous = stop
    for blend in (0.5, 5, 20, 50, 500):
        t = polyline_time(ZIGZAG, RobotParams(jerk=jerk, blend=blend))
        assert t <= stop + 1e-12
        if jerk is None:  # trapezoidal: a larger zone never slows the move down
            assert t <= previous + 1e-12
        previous = t
    assert previous < stop


def test_collinear_points_pass_at_full_speed() -> None:
    line = np.array([[0, 0, 0], [300, 0, 0], [700, 0, 0], [1000, 0, 0]], float)
    p = RobotParams(blend=10)
    assert math.isclose(polyline_time(line, p), stop_time(1000, p), rel_tol=1e-12)
    stops = polyline_time(line, RobotParams())
    assert math.isclose(stops, sum(stop_time(d, RobotParams()) for d in (300, 400, 300)))


def test_reversal_stops_even_with_blend() -> None:
    back = np.array([[0, 0, 0], [100, 0, 0], [0, 0, 0]], float)
    p = RobotParams(blend=10)
    assert math.isclose(polyline_time(back, p), 2 * stop_time(100, p), rel_tol=1e-9)


def test_degenerate_polylines() -> None:
    assert polyline_time(np.zeros((1, 3)), RobotParams()) == 0.0
    assert polyline_time(np.zeros((3, 3)), RobotParams(blend=5)) == 0.0


@pytest.mark.parametrize(
    "bad",
    [
        {"speed": 0},
        {"accel": -1},
        {"jerk": 0},
        {"blend": -1},
        {"weld": math.nan},
        {"engine": "fast"},
        {"reference": (0, 0, 0)},
    ],
)
def test_bad_params(bad: dict) -> None:
    with pytest.raises(ParameterError):
        RobotParams(**bad)
