"""The paper's secondary optimisation (SO, section 4.3 steps 1-10) as a planner-independent
post-processor: greedy line-of-sight shortcutting from the end of the route, re-sampling and
reversal, repeated until the length stops changing.

One pass (steps 1-7): ``route_i = [route[0]]``; with ``p`` the last point of ``route_i``, try
``q`` = the last point of ``route`` and move ``q`` back until segment ``pq`` is acceptable or
``q`` is ``p``'s successor; append ``q``; repeat until ``q`` is the last point. Step 8 stops
when the pass did not shorten the route; step 9 splits every segment longer than one cell into
equal pieces (so later passes can leave the old vertices and pull the path tighter) and
reverses the route. "Acceptable" is the exact segment rule of
:mod:`weldpath.environment.motion`, the same one the planners use.

Guarantees: the endpoints are kept exactly, the result is never longer than the input (each
chord replaces a sub-path it spans: triangle inequality; on a float tie the input is returned),
and every output segment passes the segment rule unless it is an input segment that already
failed it and could not be bridged; such segments are counted in ``failed_segments``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from weldpath.environment import ClearanceChecker, Environment
from weldpath.environment.clearance import BucketedMesh, point_min_dist2
from weldpath.environment.motion import (
    motion_index,
    polyline_acceptable,
    route_segment_acceptable,
    segment_acceptable,
)
from weldpath.errors import ParameterError
from weldpath.local.base import polyline_length
from weldpath.util.builder import check_types


@dataclass(frozen=True)
class ShortcutParams:
    """Parameters of the secondary optimisation (paper section 4.3).

    Attributes
    ----------
    max_passes
        Upper bound on greedy passes (default 60); the paper repeats until the length is
        unchanged, which usually takes 3-10 passes.
    min_gain
        A pass that shortens the route by no more than this many mm counts as "the length is
        the same" (step 8; default 1e-6 mm, far below any physical meaning).
    step
        Re-sampling length in mm for step 9 (default ``None``: the grid cell, the paper's 5 mm).
    resample_first
        Run step 9 (re-sample, no reversal) before the first pass (default False, as in the
        paper). An already taut-looking any-angle path (Lazy Theta*) has no shortcut between its
        own vertices, so the paper's loop would stop after one pass; re-sampling first lets the
        greedy passes leave the grid vertices and approach the tangent-arc-tangent optimum.
    both_directions
        Stop only when a pass in each direction failed to shorten the route (default False:
        the paper stops at the first pass without gain). The greedy pass keeps its first point
        fixed, so slack at the far end is only taken up by the reversed pass.
    """

    max_passes: int = 60
    min_gain: float = 1e-6
    step: float | None = None
    resample_first: bool = False
    both_directions: bool = False

    def __post_init__(self) -> None:
        check_types(self)
        if self.max_passes < 1:
            raise ParameterError(f"max_passes must be >= 1, got {self.max_passes}")
        if not self.min_gain >= 0:
            raise ParameterError(f"min_gain must be >= 0 mm, got {self.min_gain}")
        if self.step is not None and not self.step > 0:
            raise ParameterError(f"step must be a positive length in mm, got {self.step}")


@dataclass(frozen=True)
class ShortcutResult:
    """Outcome of :func:`shortcut_path`.

    Attributes
    ----------
    waypoints
        (m, 3) float mm, same first and last point as the input.
    length
        Polyline length of ``waypoints``, mm (never above ``input_length``).
    input_length
        Polyline length of the input, mm.
    passes
        Greedy passes run (steps 1-8).
    los_tests
        Exact segment tests spent.
    failed_segments
        Output segments that fail the segment rule (only input segments that already failed).
    time_s
        Wall time, s.
    """

    waypoints: np.ndarray
    length: float
    input_length: float
    passes: int
    los_tests: int
    failed_segments: int
    time_s: float

    def stats(self) -> dict[str, float]:
        """Scalar statistics for :attr:`PathResult.stats`."""
        return {
            "shortcut_passes": float(self.passes),
            "shortcut_los_tests": float(self.los_tests),
            "shortcut_failed_segments": float(self.failed_segments),
            "shortcut_time_s": self.time_s,
            "raw_length": self.input_length,
        }


@njit(cache=True)
def _greedy_pass(route: np.ndarray, clearance: float, mesh: BucketedMesh) -> tuple[np.ndarray, int]:
    """Steps 1-7: greedy shortcut from the end of the route (``mesh``: the checker's
    :attr:`~weldpath.environment.ClearanceChecker.mesh`)."""
    k = route.shape[0]
    out = np.empty((k, 3))
    out[0] = route[0]
    m = 1
    tests = 0
    p = 0
    known = np.full(k, np.nan)  # (the points' distances, each computed once)
    while p < k - 1:
        q = k - 1
        while q > p + 1:
            tests += 1
            if route_segment_acceptable(route, p, q, known, clearance, mesh):
                break
            q -= 1
        out[m] = route[q]
        m += 1
        p = q
    return out[:m].copy(), tests


@njit(cache=True)
def _resample(
    route: np.ndarray, step: float, clearance: float, mesh: BucketedMesh
) -> tuple[np.ndarray, int]:
    """Step 9: split segments longer than ``step`` into equal pieces.

    Pieces of an acceptable segment whose ends keep the clearance are acceptable (their minimum
    cannot be lower than the whole segment's). When an end is closer than the clearance (paper
    rule), the pieces are tested and the segment is left whole if one fails.
    """
    k = route.shape[0]
    counts = np.ones(k, dtype=np.int64)  # pieces per segment (last entry unused)
    tests = 0
    c2 = clearance * clearance
    piece_a = np.empty(3)
    piece_b = np.empty(3)
    for s in range(k - 1):
        a = route[s]
        b = route[s + 1]
        length = math.sqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2 + (b[2] - a[2]) ** 2)
        if length <= step * (1.0 + 1e-12):
            continue
        n = math.ceil(length / step - 1e-12)
        da2 = point_min_dist2(a, mesh)
        db2 = point_min_dist2(b, mesh)
        if min(da2, db2) < c2:
            ok = True
            for r in range(n):
                for ax in range(3):
                    piece_a[ax] = a[ax] + (b[ax] - a[ax]) * (r / n)
                    piece_b[ax] = a[ax] + (b[ax] - a[ax]) * ((r + 1) / n) if r + 1 < n else b[ax]
                tests += 1
                if not segment_acceptable(piece_a, piece_b, clearance, mesh):
                    ok = False
                    break
            if not ok:
                continue
        counts[s] = n
    total = 1
    for s in range(k - 1):
        total += counts[s]
    out = np.empty((total, 3))
    m = 0
    for s in range(k - 1):
        a = route[s]
        b = route[s + 1]
        n = counts[s]
        out[m] = a
        m += 1
        for r in range(1, n):
            for ax in range(3):
                out[m, ax] = a[ax] + (b[ax] - a[ax]) * (r / n)
            m += 1
    out[m] = route[k - 1]
    return out, tests


def shortcut_waypoints(
    waypoints: np.ndarray,
    clearance: float,
    checker: ClearanceChecker,
    step: float,
    params: ShortcutParams | None = None,
) -> ShortcutResult:
    """Secondary optimisation of ``waypoints`` (k, 3) mm against ``checker`` (lower-level form
    of :func:`shortcut_path`, also usable on a bare grid with an empty checker)."""
    params = params or ShortcutParams()
    t0 = time.perf_counter()
    pts = np.ascontiguousarray(waypoints, dtype=np.float64).reshape(-1, 3)
    clearance = float(clearance)
    mesh = motion_index(checker, clearance, step).mesh
    step = float(params.step if params.step is not None else step)
    in_len = polyline_length(pts)
    if len(pts) < 3:
        failed = int(np.count_nonzero(~polyline_acceptable(pts, clearance, mesh)))
        return ShortcutResult(
            pts.copy(), in_len, in_len, 0, len(pts) - 1, failed, time.perf_counter() - t0
        )
    tests = 0
    route = pts
    if params.resample_first:
        route, t = _resample(pts, step, clearance, mesh)
        tests += t
    route_len = in_len
    reversed_ = False
    passes = 0
    result = pts
    idle = 0  # consecutive passes without gain
    while passes < params.max_passes:
        result, t = _greedy_pass(route, clearance, mesh)
        tests += t
        passes += 1
        new_len = polyline_length(result)
        if route_len - new_len <= params.min_gain:  # step 8: the length is the same
            idle += 1
            if idle >= (2 if params.both_directions else 1):
                break
        else:
            idle = 0
            route_len = new_len
        route, t = _resample(result, step, clearance, mesh)  # step 9
        tests += t
        route = np.ascontiguousarray(route[::-1])
        reversed_ = not reversed_
    if reversed_:
        result = result[::-1]
    result = np.ascontiguousarray(result)
    out_len = polyline_length(result)
    if out_len > in_len:  # only possible through rounding: keep the input
        result, out_len = pts.copy(), in_len
    result[0], result[-1] = pts[0], pts[-1]
    ok = polyline_acceptable(result, clearance, mesh)
    tests += len(ok)
    return ShortcutResult(
        result, out_len, in_len, passes, tests, int(np.count_nonzero(~ok)), time.perf_counter() - t0
    )


def shortcut_path(
    env: Environment, waypoints: np.ndarray, params: ShortcutParams | None = None
) -> ShortcutResult:
    """The paper's secondary optimisation (section 4.3) of any planner's path ``waypoints``
    (k, 3) mm in ``env``: shorter or equal, same endpoints, every segment acceptable."""
    return shortcut_waypoints(waypoints, env.clearance, env.checker, env.grid.cell, params)
