"""Joint-space motion: RRT-Connect and its shortcut pass on a toy joint space, motion times.

The toy space: six joints in [-pi, pi]; a wall across joint 1 at |q1| < 0.2 with one narrow
hole where |q2| < 0.2 and |q3| < 0.2. Start and goal lie on either side of the wall, away
from the hole, so the straight segment is blocked and every path must thread the hole.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from weldpath.errors import ParameterError
from weldpath.robot.motion import JOINT_PLANNERS, RRTParams, rrt_connect, shortcut
from weldpath.robot.motion.params import ArmLegParams
from weldpath.robot.motion.rrt import path_length
from weldpath.robot.motion.timing import (
    axis_lower_bound,
    motion_time,
    straight_pieces,
    trapezoid_time,
)

LOWER = np.full(6, -math.pi)
UPPER = np.full(6, math.pi)
HOLE = 0.2
START = np.array([-1.0, 1.0, 1.0, 0.3, -0.2, 0.5])
GOAL = np.array([1.0, -1.0, 1.2, -0.4, 0.1, -0.6])


def blocked(q: np.ndarray) -> np.ndarray:
    q = np.atleast_2d(q)
    wall = np.abs(q[:, 0]) < 0.2
    hole = (np.abs(q[:, 1]) < HOLE) & (np.abs(q[:, 2]) < HOLE)
    return np.asarray(wall & ~hole)


class Toy:
    """The toy validity, exact: a segment is valid when the part of it inside the wall's
    slab lies in the (convex) hole, i.e. both ends of that part do."""

    def __init__(self) -> None:
        self.segments = 0

    def valid(self, qs: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(qs)
        inside = np.all((q >= LOWER) & (q <= UPPER), axis=1)
        return np.asarray(inside & ~blocked(q))

    def valid_segment(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        self.segments += 1
        if not self.valid(np.array([q0, q1])).all():
            return False
        d = q1[0] - q0[0]
        if abs(d) < 1e-15:
            return bool(abs(q0[0]) >= 0.2 or not blocked(q0)[0])
        ta, tb = sorted(((-0.2 - q0[0]) / d, (0.2 - q0[0]) / d))
        ta, tb = max(ta, 0.0), min(tb, 1.0)
        if ta >= tb:
            return True
        ends = q0 + np.array([[ta], [tb]]) * (q1 - q0)
        return bool(np.all(np.abs(ends[:, 1:3]) < HOLE - 1e-12))


def dense_valid(path: np.ndarray, res: float = 5e-4) -> bool:
    """Every segment of ``path`` sampled ``res`` rad apart is valid (independent of the
    segment test above)."""
    for a, b in itertools.pairwise(path):
        n = max(2, math.ceil(float(np.linalg.norm(b - a)) / res) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        if not Toy().valid(a + t * (b - a)).all():
            return False
    return True


@pytest.fixture(scope="module")
def solved() -> object:
    return rrt_connect(START, GOAL, LOWER, UPPER, Toy(), np.random.default_rng(7))


def test_rrt_connect_threads_the_narrow_hole(solved: object) -> None:
    from weldpath.robot.motion.rrt import RRTResult

    assert isinstance(solved, RRTResult)
    assert not Toy().valid_segment(START, GOAL)  # the straight move is blocked
    assert solved.success and solved.iterations > 0 and solved.nodes > 2
    path = solved.path
    np.testing.assert_array_equal(path[0], START)
    np.testing.assert_array_equal(path[-1], GOAL)
    assert np.all((path >= LOWER) & (path <= UPPER))
    assert dense_valid(path)
    # it crosses the wall through the hole
    t = np.linspace(0, 1, 200)[:, None]
    dense = np.concatenate([a + t * (b - a) for a, b in itertools.pairwise(path)])
    inwall = dense[np.abs(dense[:, 0]) < 0.2]
    assert len(inwall) and np.all(np.abs(inwall[:, 1:3]) < HOLE)
    assert solved.length == pytest.approx(path_length(path))
    assert solved.length <= solved.raw_length and 0.0 <= solved.shortcut_gain < 1.0


def test_rrt_connect_is_deterministic_under_a_seed(solved: object) -> None:
    from weldpath.robot.motion.rrt import RRTResult

    assert isinstance(solved, RRTResult)
    again = rrt_connect(START, GOAL, LOWER, UPPER, Toy(), np.random.default_rng(7))
    np.testing.assert_array_equal(again.path, solved.path)
    assert again.iterations == solved.iterations
    other = rrt_connect(START, GOAL, LOWER, UPPER, Toy(), np.random.default_rng(9))
    assert other.success and not np.array_equal(other.path, solved.path)


def test_restarts_cut_the_heavy_tail() -> None:
    """Seed 10 grows trees that miss the hole for tens of thousands of iterations (27,416 in
    the bench's 10 s); grown again from their roots after 2000 iterations, the trees thread
    it soon after, validly, the same way under the same seed. The random stream does not
    depend on the trees, so a restart every 1000 iterations is at the same trees and stream
    position at 2000 and finds the same path."""
    no = RRTParams(iterations=6000, restart=None, shortcut_iterations=0)
    assert not rrt_connect(START, GOAL, LOWER, UPPER, Toy(), np.random.default_rng(10), no).success
    every = RRTParams(iterations=6000, restart=2000, shortcut_iterations=0)
    r = rrt_connect(START, GOAL, LOWER, UPPER, Toy(), np.random.default_rng(10), every)
    assert r.success and 2000 < r.iterations < 4000 and dense_valid(r.path)
    again = dataclasses.replace(every, restart=1000)
    other = rrt_connect(START, GOAL, LOWER, UPPER, Toy(), np.random.default_rng(10), again)
    np.testing.assert_array_equal(other.path, r.path)
    with pytest.raises(ParameterError):
        RRTParams(restart=0)


def test_rrt_connect_refuses_invalid_ends_and_reports_failure() -> None:
    inside_wall = np.array([0.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    r = rrt_connect(inside_wall, GOAL, LOWER, UPPER, Toy(), np.random.default_rng(0))
    assert not r.success and r.path.shape == (0, 6) and r.iterations == 0
    outside = GOAL.copy()
    outside[3] = 4.0
    assert not rrt_connect(START, outside, LOWER, UPPER, Toy(), np.random.default_rng(0)).success
    tiny = RRTParams(iterations=3, shortcut_iterations=0)
    r = rrt_connect(START, GOAL, LOWER, UPPER, Toy(), np.random.default_rng(0), tiny)
    assert not r.success and r.iterations == 3 and math.isnan(r.length)
    free = rrt_connect(START, START + 0.05, LOWER, UPPER, Toy(), np.random.default_rng(0))
    assert free.success and len(free.path) == 2 and free.iterations == 0  # straight is valid


@pytest.mark.parametrize("seed", range(6))
def test_shortcut_never_lengthens_and_keeps_validity(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # a valid zig-zag through the hole: random detours on both sides of the wall
    before = START + (np.array([-0.7, 0, 0, 0, 0, 0]) - START) * np.linspace(0, 1, 6)[:, None]
    before = before + rng.uniform(-0.15, 0.15, before.shape) * np.r_[0, 1, 1, 1, 1, 1]
    before[0] = START
    hole = np.array([[-0.3, 0.0, 0.0, 0.0, 0.0, 0.0], [0.3, 0.0, 0.0, 0.0, 0.0, 0.0]])
    after_wall = hole[1] + (GOAL - hole[1]) * np.linspace(0, 1, 6)[1:, None]
    zig = np.vstack([before, hole, after_wall])
    if not dense_valid(zig):
        pytest.skip("this random zig-zag itself touches the wall")
    out = shortcut(zig, Toy(), rng, 50)
    assert path_length(out) <= path_length(zig) + 1e-12
    np.testing.assert_array_equal(out[0], zig[0])
    np.testing.assert_array_equal(out[-1], zig[-1])
    assert dense_valid(out)
    assert len(out) < len(zig)


def test_the_planner_is_registered_and_params_are_checked() -> None:
    assert "rrt-connect" in JOINT_PLANNERS
    assert JOINT_PLANNERS["rrt-connect"].plan is rrt_connect
    with pytest.raises(ParameterError, match="joint-space planner"):
        ArmLegParams(planner="prm")
    with pytest.raises(ParameterError, match="step"):
        RRTParams(step=0.0)
    with pytest.raises(ParameterError, match="goal_bias"):
        ArmLegParams(goal_bias=2.0)
    assert ArmLegParams().rrt == RRTParams()


# --- motion times -------------------------------------------------------------------------

V = np.array([2.0, 1.5, 2.5, 4.0, 3.0, 5.0])
A = np.array([5.0, 3.0, 6.0, 10.0, 8.0, 12.0])


def brute_force_time(path: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float = 4e-4) -> float:
    """Time-step every straight segment from rest to rest: each step takes the highest
    speed the axes allow (speed, acceleration, and braking to rest within the remaining
    distance), the constraints applied to every axis's own velocity."""
    total = 0.0
    for d in np.diff(path, axis=0):
        if not np.any(d):
            continue
        s, sd, t = 0.0, 0.0, 0.0
        while s < 1.0:
            # per-axis: |d_j| * sd <= v_j, |d_j| * dsd/dt <= a_j
            up = min(float(np.min(a[d != 0] / np.abs(d[d != 0]))) * dt + sd,
                     float(np.min(v[d != 0] / np.abs(d[d != 0]))))  # fmt: skip
            brake = float(np.min(a[d != 0] / np.abs(d[d != 0])))
            # stay able to stop: sd^2 / (2 brake) <= remaining
            up = min(up, math.sqrt(max(2.0 * brake * (1.0 - s), 0.0)))
            sd = max(up, 1e-9)
            s += sd * dt
            t += dt
        total += t
    return total


def test_a_single_axis_trapezoid_and_triangle_by_hand() -> None:
    path = np.zeros((2, 6))
    path[1, 1] = 2.0  # axis 2: v 1.5, a 3: reaches 1.5 after 0.5 s, 0.375 rad each way
    assert motion_time(path, V, A).total == pytest.approx(2.0 / 1.5 + 1.5 / 3.0)
    path[1, 1] = 0.5  # below 0.75: a triangle, 2 sqrt(0.5/3)
    assert motion_time(path, V, A).total == pytest.approx(2.0 * math.sqrt(0.5 / 3.0))
    assert trapezoid_time(2.0, 1.5, 3.0) == pytest.approx(2.0 / 1.5 + 0.5)


def test_the_slowest_axis_governs_and_corners_stop() -> None:
    # axis 1 moves 1 rad (v 2, a 5), axis 4 moves 3 rad (v 4, a 10): speeds 2/1 vs 4/3
    # and accelerations 5/1 vs 10/3 in path units: V = 4/3, A = 10/3 -> trapezoid
    path = np.zeros((2, 6))
    path[1, 0], path[1, 3] = 1.0, 3.0
    big_v, big_a = 4.0 / 3.0, 10.0 / 3.0
    t = motion_time(path, V, A)
    assert t.total == pytest.approx(1.0 / big_v + big_v / big_a) and t.stops == 0
    # the same move split into collinear pieces: the same time (no stop)
    split = np.array([path[0], 0.3 * path[1], 0.7 * path[1], path[1]])
    assert motion_time(split, V, A).total == pytest.approx(t.total)
    assert len(straight_pieces(split)) == 1
    # out and back: a corner, two rest-to-rest moves
    back = np.array([path[0], path[1], path[0]])
    r = motion_time(back, V, A)
    assert r.stops == 1 and r.total == pytest.approx(2.0 * t.total)
    assert motion_time(path[:1], V, A).total == 0.0


@pytest.mark.parametrize("seed", range(4))
def test_motion_time_against_brute_force_integration(seed: int) -> None:
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.uniform(-0.8, 0.8, (4, 6)), axis=0)
    exact = motion_time(path, V, A).total
    brute = brute_force_time(path, V, A)
    assert brute == pytest.approx(exact, rel=5e-3)
    # no path beats the slowest axis alone
    assert axis_lower_bound(path[0], path[-1], V, A) <= exact + 1e-12


def test_without_accelerations_the_ramp_is_used() -> None:
    path = np.zeros((2, 6))
    path[1, 0] = 3.0
    t = motion_time(path, V, None, ramp_s=0.5)  # a = 4 rad/s^2 on axis 1
    assert t.total == pytest.approx(3.0 / 2.0 + 2.0 / 4.0)
    with pytest.raises(ParameterError):
        motion_time(path, np.zeros(6), None)


@pytest.mark.parametrize("checks", [0, 3, 12])
def test_the_shortcut_pass_keeps_its_check_budget(checks: int) -> None:
    """At most ``checks`` segment checks, the same path for the same seed, and still valid
    and never longer when the budget runs out."""
    raw = rrt_connect(START, GOAL, LOWER, UPPER, Toy(), np.random.default_rng(7),
                      RRTParams(shortcut_iterations=0, shortcut_checks=0)).path  # fmt: skip
    assert len(raw) > 3
    runs = []
    for _ in range(2):
        v = Toy()  # (counts its segment checks)
        out = shortcut(raw, v, np.random.default_rng(1), 100, checks=checks, patience=5)
        assert v.segments <= checks
        assert path_length(out) <= path_length(raw) + 1e-12 and dense_valid(out)
        np.testing.assert_array_equal(out[[0, -1]], raw[[0, -1]])
        runs.append(out)
    np.testing.assert_array_equal(runs[0], runs[1])
    if checks == 0:
        np.testing.assert_array_equal(runs[0], raw)


def test_rrt_connect_counts_its_checks(solved: object) -> None:
    from weldpath.robot.motion.rrt import RRTResult

    assert isinstance(solved, RRTResult)
    assert solved.checks > 0 and 0 < solved.shortcut_checks <= RRTParams().shortcut_checks


def test_a_jerk_limit_gives_the_s_curve_by_hand() -> None:
    """One axis, 1 rad, jerk 2 rad/s³, speed and acceleration never reached: four jerk phases
    of tau each (+J, -J, -J, +J), 2 J tau³ = 1, so T = 4 tau = 4 (1 / (2 J))^(1/3)."""
    path = np.zeros((2, 6))
    path[1, 0] = 1.0
    big = np.full(6, 100.0)
    t = motion_time(path, big, big, jerk=np.full(6, 2.0))
    assert t.total == pytest.approx(4.0 * (1.0 / 4.0) ** (1.0 / 3.0), rel=1e-6)
    # the slowest axis governs the jerk too: axis 4 moving 3 rad with jerk 30 is J = 10 in
    # path units, axis 1 (1 rad, jerk 2) is J = 2
    path[1, 3] = 3.0
    jerk = np.full(6, 100.0)
    jerk[0], jerk[3] = 2.0, 30.0
    assert motion_time(path, big, big, jerk=jerk).total == pytest.approx(t.total, rel=1e-6)
    with pytest.raises(ParameterError, match="jerk"):
        motion_time(path, big, big, jerk=np.zeros(6))


@pytest.mark.parametrize("seed", range(4))
def test_a_jerk_limit_only_lengthens_and_a_huge_one_changes_nothing(seed: int) -> None:
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.uniform(-0.8, 0.8, (4, 6)), axis=0)
    plain = motion_time(path, V, A).total
    jerk = rng.uniform(2.0, 40.0, 6)
    limited = motion_time(path, V, A, jerk=jerk)
    assert limited.total >= plain - 1e-9 and limited.stops == motion_time(path, V, A).stops
    assert motion_time(path, V, A, jerk=np.full(6, 1e9)).total == pytest.approx(plain, rel=1e-3)
    assert axis_lower_bound(path[0], path[-1], V, A) <= limited.total + 1e-12
