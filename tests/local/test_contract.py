"""The local-planner contract, for every planner in the registry (after OMPL's PlannerTest):
endpoints, exact clearance, honest length, determinism under a seed, statuses for impossible
queries, start == goal, and the shortcut never lengthening a planner's path."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from tests.local.scenes import UP, assert_path_keeps_rule, boxes_workpiece, params_with

from weldpath.environment import Environment, build_environment
from weldpath.errors import JointError
from weldpath.inputs import Joint
from weldpath.local import PLANNERS, PathStatus, plan_path, polyline_length
from weldpath.local.shortcut import shortcut_path

NAMES = sorted(PLANNERS)
#: Small budgets for iterative planners (ignored by planners without these fields).
FAST = {"iterations": 4, "ants": 6}

Box = tuple[tuple[float, float, float], tuple[float, float, float]]


@functools.lru_cache(maxsize=64)
def scene_env(
    plate: Box, walls: tuple[Box, ...], a: tuple[float, float], b: tuple[float, float]
) -> Environment | None:
    """A plate with walls standing on (or floating over) it and two joints on its top face;
    None if a joint has no free cell (a wall sits on it)."""
    work = boxes_workpiece(plate, *walls)
    top = plate[1][2] + plate[0][2] / 2
    joints = [
        Joint("a", np.array([a[0], a[1], top]), UP),
        Joint("b", np.array([b[0], b[1], top]), UP),
    ]
    try:
        return build_environment(work, joints)
    except JointError:
        return None


@st.composite
def scenes(draw: st.DrawFn) -> tuple:
    f = functools.partial(st.floats, allow_nan=False, allow_infinity=False)
    sx, sy, sz = draw(f(70, 110)), draw(f(40, 80)), draw(f(2, 8))
    plate = ((round(sx, 1), round(sy, 1), round(sz, 1)), (0.0, 0.0, 0.0))
    walls = []
    for _ in range(draw(st.sampled_from([1, 2, 1, 0]))):
        ex, ey, ez = draw(f(2, 12)), draw(f(10, sy)), draw(f(8, 40))
        cx, cy = draw(f(-15, 15)), draw(f(-10, 10))
        lift = draw(st.sampled_from([0.0, 0.0, 6.0]))  # standing on the plate, or floating
        cz = sz / 2 + ez / 2 + lift
        walls.append(
            ((round(ex, 1), round(ey, 1), round(ez, 1)), (round(cx, 1), round(cy, 1), round(cz, 1)))
        )
    a = (round(draw(f(-sx / 2 + 6, -22)), 1), round(draw(f(-12, 12)), 1))
    b = (round(draw(f(22, sx / 2 - 6)), 1), round(draw(f(-12, 12)), 1))
    return plate, tuple(walls), a, b


SETTINGS = settings(
    max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)


def _params(name: str) -> object:
    return params_with(name, **FAST)


@pytest.mark.parametrize("name", NAMES)
@SETTINGS
@given(scenes())
def test_found_paths_keep_the_contract(name: str, scene: tuple) -> None:
    env = scene_env(*scene)
    assume(env is not None)
    assert env is not None
    a, b = env.virtual[0].position, env.virtual[1].position
    res = plan_path(env, a, b, name, _params(name), np.random.default_rng(3))
    assert res.planner == name
    assert res.time_s >= 0.0
    if not res.found:
        assert res.status in (PathStatus.NO_PATH, PathStatus.STOPPED)
        assert res.waypoints.shape == (0, 3) and res.length == float("inf")
        return
    w = res.waypoints
    assert w.ndim == 2 and w.shape[1] == 3 and len(w) >= 2
    assert np.array_equal(w[0], a) and np.array_equal(w[-1], b)
    assert res.length == pytest.approx(polyline_length(w), rel=1e-9, abs=1e-9)
    assert res.length >= np.linalg.norm(b - a) - 1e-9
    assert_path_keeps_rule(env, w)  # exact distances from the clearance checker
    sc = shortcut_path(env, w)
    assert sc.length <= res.length + 1e-9
    assert sc.failed_segments == 0
    assert np.array_equal(sc.waypoints[0], a) and np.array_equal(sc.waypoints[-1], b)


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=4, deadline=None, derandomize=True)
@given(scenes())
def test_same_seed_same_path(name: str, scene: tuple) -> None:
    env = scene_env(*scene)
    assume(env is not None)
    assert env is not None
    a, b = env.virtual[0].position, env.virtual[1].position
    one = plan_path(env, a, b, name, _params(name), np.random.default_rng(11))
    two = plan_path(env, a, b, name, _params(name), np.random.default_rng(11))
    assert one.status == two.status
    assert np.array_equal(one.waypoints, two.waypoints)
    assert one.length == two.length or (np.isinf(one.length) and np.isinf(two.length))


@functools.lru_cache(maxsize=1)
def block_env() -> Environment:
    """A closed 60 mm block (sealed interior) on a plate, one joint on the plate."""
    work = boxes_workpiece(
        ((120.0, 80.0, 4.0), (0.0, 0.0, 0.0)), ((60.0, 60.0, 60.0), (20.0, 0.0, 32.0))
    )
    joints = [Joint("a", np.array([-45.0, 0.0, 2.0]), UP), Joint("b", np.array([-40.0, 20, 2]), UP)]
    return build_environment(work, joints)


@pytest.mark.parametrize("name", NAMES)
def test_goal_sealed_inside_a_block_is_refused_quickly(name: str) -> None:
    env = block_env()
    inside = np.array([20.0, 0.0, 30.0])
    res = plan_path(env, env.virtual[0].position, inside, name, _params(name))
    assert res.status in (PathStatus.INVALID_GOAL, PathStatus.NO_PATH)
    assert res.waypoints.shape == (0, 3)


@pytest.mark.parametrize("name", NAMES)
def test_start_in_an_obstacle_is_invalid(name: str) -> None:
    env = block_env()
    in_plate = np.array([-45.0, 0.0, 0.0])  # inside the plate's obstacle shell
    res = plan_path(env, in_plate, env.virtual[1].position, name, _params(name))
    assert res.status is PathStatus.INVALID_START


@pytest.mark.parametrize("name", NAMES)
def test_start_equals_goal(name: str) -> None:
    env = block_env()
    a = env.virtual[0].position
    res = plan_path(env, a, a, name, _params(name))
    assert res.status is PathStatus.FOUND
    assert res.length == 0.0
    assert np.array_equal(res.waypoints[0], a) and np.array_equal(res.waypoints[-1], a)
