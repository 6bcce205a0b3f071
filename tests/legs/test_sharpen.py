"""sharpen_estimates: a planned leg much longer than its estimate raises the estimates round it."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import cdist

from weldpath.legs.estimate import SHARPEN_EXCESS, sharpen_estimates
from weldpath.legs.matrix import LegMatrix, PlannedLeg, straight_matrix


def _matrix(points: np.ndarray) -> LegMatrix:
    legs = straight_matrix(points, [f"j{i}" for i in range(len(points))])
    legs.estimate = cdist(points, points)
    return legs


def _plan(legs: LegMatrix, i: int, j: int, length: float) -> None:
    legs.set_leg(
        i, j, PlannedLeg(length, np.stack([legs.points[i], legs.points[j]]), "planner"), True
    )


def test_two_rows_behind_a_sheet_are_raised_together() -> None:
    """Two rows of welds 1,000 mm apart, estimated at the straight line; one pair planned at
    2,000 mm raises every pair between the rows to about 2,000 less the walk along the rows,
    and leaves the pairs inside a row alone."""
    row = np.arange(5)[:, None] * np.array([[25.0, 0.0, 0.0]])
    pts = np.vstack([row, row + np.array([0.0, 1000.0, 0.0])])
    legs = _matrix(pts)
    before = legs.estimate.copy()  # type: ignore[union-attr]
    _plan(legs, 0, 5, 2000.0)
    raised = sharpen_estimates(legs, [(0, 5)])
    est = legs.estimate
    assert est is not None and raised > 0
    for i in range(5):
        for j in range(5, 10):
            want = max(before[i, j], 2000.0 - before[i, 0] - before[5, j])
            assert est[i, j] == est[j, i] == want
    np.testing.assert_array_equal(est[:5, :5], before[:5, :5])
    np.testing.assert_array_equal(est[5:, 5:], before[5:, 5:])


def test_a_leg_near_its_estimate_changes_nothing() -> None:
    """A leg at most SHARPEN_EXCESS longer than its estimate, or a pair not planned, changes no
    estimate."""
    pts = np.random.default_rng(1).uniform(0, 500, (12, 3))
    legs = _matrix(pts)
    before = legs.estimate.copy()  # type: ignore[union-attr]
    _plan(legs, 2, 7, float(before[2, 7]) + SHARPEN_EXCESS - 1.0)
    assert sharpen_estimates(legs, [(2, 7), (3, 4)]) == 0
    np.testing.assert_array_equal(legs.estimate, before)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(3, 25),
    factor=st.floats(1.0, 6.0),
    legs_planned=st.integers(1, 4),
)
def test_estimates_stay_symmetric_and_only_rise(
    seed: int, n: int, factor: float, legs_planned: int
) -> None:
    """Whatever is planned: the estimates stay symmetric with a zero diagonal, never fall, and
    no raised entry exceeds the longest planned leg that raised it."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 1000, (n, 3))
    legs = _matrix(pts)
    before = legs.estimate.copy()  # type: ignore[union-attr]
    pairs = []
    for _ in range(legs_planned):
        i, j = sorted(rng.choice(n, 2, replace=False).tolist())
        _plan(legs, i, j, float(before[i, j]) * factor + 1.0)
        pairs.append((i, j))
    sharpen_estimates(legs, pairs)
    est = legs.estimate
    assert est is not None
    np.testing.assert_array_equal(est, est.T)
    assert (np.diag(est) == 0).all()
    assert (est >= before).all()
    top = max(float(legs.dist[p]) for p in pairs)
    assert (est[est > before] <= top + 1e-9).all()
