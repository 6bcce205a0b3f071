"""The secondary optimisation (paper section 4.3) as a post-processor for any path."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tests.local.scenes import assert_path_keeps_rule, pillar_env

from weldpath.environment import Environment
from weldpath.environment.labelling import BLOCKED
from weldpath.environment.motion import segments_acceptable
from weldpath.errors import ParameterError
from weldpath.local import PLANNERS, plan_path, polyline_length
from weldpath.local.shortcut import ShortcutParams, shortcut_path


@functools.lru_cache(maxsize=1)
def _env() -> Environment:
    return pillar_env(angle_deg=30.0, offset=(1.3, -0.4))


@pytest.fixture(scope="module")
def env() -> Environment:
    return _env()


def _ends(env: Environment) -> tuple[np.ndarray, np.ndarray]:
    return env.virtual[0].position, env.virtual[1].position


def test_shortcut_of_a_grid_path_is_shorter_tight_and_valid(env: Environment) -> None:
    raw = plan_path(env, *_ends(env), "astar6")
    sc = shortcut_path(env, raw.waypoints)
    assert sc.input_length == pytest.approx(raw.length)
    assert sc.length < 0.9 * raw.length
    assert sc.length == pytest.approx(polyline_length(sc.waypoints))
    assert np.array_equal(sc.waypoints[0], raw.waypoints[0])
    assert np.array_equal(sc.waypoints[-1], raw.waypoints[-1])
    assert sc.failed_segments == 0 and sc.passes >= 2 and sc.los_tests > 0
    assert_path_keeps_rule(env, sc.waypoints)
    # the greedy passes leave nothing to bridge: running it again cannot shorten it much
    again = shortcut_path(env, sc.waypoints)
    assert again.length <= sc.length + 1e-9
    assert again.length > sc.length - 0.01 * sc.length


def test_a_failing_input_segment_is_kept_and_reported(env: Environment) -> None:
    a, b = _ends(env)
    sc = shortcut_path(env, np.stack([a, b]))  # straight through the pillar
    assert sc.failed_segments == 1
    assert np.array_equal(sc.waypoints, np.stack([a, b]))
    # bridged when a detour exists in the input: the bad segment disappears
    raw = plan_path(env, a, b, "astar26").waypoints
    bad = np.concatenate([raw[:3], [[0.0, 0.0, 0.0]], raw[3:]])  # a spike into the pillar
    assert not segments_acceptable(bad, env.clearance, env.checker).all()
    out = shortcut_path(env, bad)
    assert out.failed_segments == 0
    assert segments_acceptable(out.waypoints, env.clearance, env.checker).all()


def test_degenerate_inputs(env: Environment) -> None:
    a, _ = _ends(env)
    one = shortcut_path(env, a[None])
    assert one.waypoints.shape == (1, 3) and one.length == 0.0
    two = shortcut_path(env, np.stack([a, a]))
    assert two.length == 0.0 and two.failed_segments == 0


def test_resample_first_tightens_an_any_angle_path(env: Environment) -> None:
    raw = plan_path(
        env, *_ends(env), "lazy-theta", PLANNERS["lazy-theta"].make_params(shortcut=False)
    )
    paper = shortcut_path(env, raw.waypoints)
    first = shortcut_path(
        env, raw.waypoints, ShortcutParams(resample_first=True, step=2.5, both_directions=True)
    )
    assert paper.length <= raw.length + 1e-9
    assert first.length < paper.length - 0.05
    assert first.failed_segments == 0


@pytest.mark.parametrize("kw", [{"max_passes": 0}, {"min_gain": -1.0}, {"step": 0.0}])
def test_bad_parameters(kw: dict) -> None:
    with pytest.raises(ParameterError):
        ShortcutParams(**kw)


@st.composite
def polylines(draw: st.DrawFn) -> np.ndarray:
    """Random polylines over free cell centres and arbitrary points around the pillar."""
    env = _env()
    free = np.argwhere((env.grid.flags & BLOCKED) == 0)
    n = draw(st.integers(2, 12))
    pts = []
    for _ in range(n):
        if draw(st.booleans()):
            pts.append(env.grid.index_to_world(free[draw(st.integers(0, len(free) - 1))]))
        else:
            pts.append(
                np.array(
                    [draw(st.floats(-70, 70)), draw(st.floats(-40, 40)), draw(st.floats(-20, 20))]
                )
            )
    return np.array(pts)


@settings(max_examples=60, deadline=None)
@given(polylines())
def test_shortcut_never_lengthens_and_reports_honestly(pts: np.ndarray) -> None:
    env = _env()
    sc = shortcut_path(env, pts)
    assert sc.length <= polyline_length(pts) + 1e-9
    assert np.array_equal(sc.waypoints[0], pts[0]) and np.array_equal(sc.waypoints[-1], pts[-1])
    ok = segments_acceptable(sc.waypoints, env.clearance, env.checker)
    assert sc.failed_segments == int(np.count_nonzero(~ok))
    if segments_acceptable(pts, env.clearance, env.checker).all():
        assert sc.failed_segments == 0


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10**6))
def test_shortcut_never_lengthens_planner_paths(seed: int) -> None:
    env = _env()
    rng = np.random.default_rng(seed)
    free = np.argwhere((env.grid.flags & BLOCKED) == 0)
    a, b = env.grid.index_to_world(free[rng.choice(len(free), 2)])
    for name in ("astar6", "astar26"):
        raw = plan_path(env, a, b, name)
        if not raw.found:
            continue
        sc = shortcut_path(env, raw.waypoints)
        assert sc.length <= raw.length + 1e-9
        assert sc.failed_segments == 0
