"""Exact point/segment-to-triangle distance kernels (Numba), shared by grid and clearance code.

All functions take plain float64 scalars/arrays so they can be called from other ``@njit``
code (grid labelling, line-of-sight tests, the plan checker). Closest-point formulas follow the
standard region tests of Ericson, *Real-Time Collision Detection* (2005), sections 5.1.5 and 5.1.9.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _dot(ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> float:
    return ax * bx + ay * by + az * bz


@njit(cache=True)
def point_triangle_dist2(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Squared distance from point ``p`` (3,) to the triangle ``a, b, c`` (closed set)."""
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    acx, acy, acz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    apx, apy, apz = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    d1 = _dot(abx, aby, abz, apx, apy, apz)
    d2 = _dot(acx, acy, acz, apx, apy, apz)
    if d1 <= 0.0 and d2 <= 0.0:  # vertex region a
        return apx * apx + apy * apy + apz * apz
    bpx, bpy, bpz = p[0] - b[0], p[1] - b[1], p[2] - b[2]
    d3 = _dot(abx, aby, abz, bpx, bpy, bpz)
    d4 = _dot(acx, acy, acz, bpx, bpy, bpz)
    if d3 >= 0.0 and d4 <= d3:  # vertex region b
        return bpx * bpx + bpy * bpy + bpz * bpz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:  # edge ab
        v = d1 / (d1 - d3)
        qx, qy, qz = apx - v * abx, apy - v * aby, apz - v * abz
        return qx * qx + qy * qy + qz * qz
    cpx, cpy, cpz = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    d5 = _dot(abx, aby, abz, cpx, cpy, cpz)
    d6 = _dot(acx, acy, acz, cpx, cpy, cpz)
    if d6 >= 0.0 and d5 <= d6:  # vertex region c
        return cpx * cpx + cpy * cpy + cpz * cpz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:  # edge ac
        w = d2 / (d2 - d6)
        qx, qy, qz = apx - w * acx, apy - w * acy, apz - w * acz
        return qx * qx + qy * qy + qz * qz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:  # edge bc
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        qx = bpx - w * (c[0] - b[0])
        qy = bpy - w * (c[1] - b[1])
        qz = bpz - w * (c[2] - b[2])
        return qx * qx + qy * qy + qz * qz
    denom = 1.0 / (va + vb + vc)  # face region
    v = vb * denom
    w = vc * denom
    qx = apx - v * abx - w * acx
    qy = apy - v * aby - w * acy
    qz = apz - v * abz - w * acz
    return qx * qx + qy * qy + qz * qz


@njit(cache=True)
def paper_rule_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """The paper's obstacle test quantity: the perpendicular distance from ``p`` to the plane
    of the triangle if the projection of ``p`` falls inside the triangle, else ``inf``."""
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    acx, acy, acz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    nx = aby * acz - abz * acy
    ny = abz * acx - abx * acz
    nz = abx * acy - aby * acx
    nn = nx * nx + ny * ny + nz * nz
    if nn <= 0.0:
        return np.inf
    apx, apy, apz = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    # barycentric coordinates of the projection
    d00 = _dot(abx, aby, abz, abx, aby, abz)
    d01 = _dot(abx, aby, abz, acx, acy, acz)
    d11 = _dot(acx, acy, acz, acx, acy, acz)
    d20 = _dot(apx, apy, apz, abx, aby, abz)
    d21 = _dot(apx, apy, apz, acx, acy, acz)
    den = d00 * d11 - d01 * d01
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    if v < 0.0 or w < 0.0 or v + w > 1.0:
        return np.inf
    return abs(_dot(apx, apy, apz, nx, ny, nz)) / np.sqrt(nn)


@njit(cache=True)
def segment_segment_dist2(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> float:
    """Squared distance between segments ``p1q1`` and ``p2q2`` (degenerate ones allowed)."""
    d1x, d1y, d1z = q1[0] - p1[0], q1[1] - p1[1], q1[2] - p1[2]
    d2x, d2y, d2z = q2[0] - p2[0], q2[1] - p2[1], q2[2] - p2[2]
    rx, ry, rz = p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]
    a = _dot(d1x, d1y, d1z, d1x, d1y, d1z)
    e = _dot(d2x, d2y, d2z, d2x, d2y, d2z)
    f = _dot(d2x, d2y, d2z, rx, ry, rz)
    eps = 1e-18
    if a <= eps and e <= eps:
        return rx * rx + ry * ry + rz * rz
    if a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = _dot(d1x, d1y, d1z, rx, ry, rz)
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = _dot(d1x, d1y, d1z, d2x, d2y, d2z)
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    dx = (p1[0] + d1x * s) - (p2[0] + d2x * t)
    dy = (p1[1] + d1y * s) - (p2[1] + d2y * t)
    dz = (p1[2] + d1z * s) - (p2[2] + d2z * t)
    return dx * dx + dy * dy + dz * dz


@njit(cache=True)
def segment_hits_triangle(
    p: np.ndarray, q: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
) -> bool:
    """True if segment ``pq`` crosses the interior or boundary of triangle ``abc``
    (Moller-Trumbore with the ray parameter limited to [0, 1])."""
    dx, dy, dz = q[0] - p[0], q[1] - p[1], q[2] - p[2]
    e1x, e1y, e1z = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    e2x, e2y, e2z = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    px = dy * e2z - dz * e2y
    py = dz * e2x - dx * e2z
    pz = dx * e2y - dy * e2x
    det = _dot(e1x, e1y, e1z, px, py, pz)
    if abs(det) < 1e-14:
        return False  # parallel: covered by the edge/endpoint distance tests
    inv = 1.0 / det
    tx, ty, tz = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    u = _dot(tx, ty, tz, px, py, pz) * inv
    if u < 0.0 or u > 1.0:
        return False
    qx = ty * e1z - tz * e1y
    qy = tz * e1x - tx * e1z
    qz = tx * e1y - ty * e1x
    v = _dot(dx, dy, dz, qx, qy, qz) * inv
    if v < 0.0 or u + v > 1.0:
        return False
    t = _dot(e2x, e2y, e2z, qx, qy, qz) * inv
    return 0.0 <= t <= 1.0


@njit(cache=True)
def segment_triangle_dist2(p: np.ndarray, q: np.ndarray, tri: np.ndarray) -> float:
    """Squared distance between segment ``pq`` and triangle ``tri`` (3, 3); 0 if they meet.

    If the segment does not cross the triangle, the closest pair has one point on the
    segment's end points or on one of the triangle's edges, so five sub-distances suffice.
    """
    a, b, c = tri[0], tri[1], tri[2]
    if segment_hits_triangle(p, q, a, b, c):
        return 0.0
    best = point_triangle_dist2(p, a, b, c)
    d = point_triangle_dist2(q, a, b, c)
    best = min(best, d)
    best = min(best, segment_segment_dist2(p, q, a, b))
    best = min(best, segment_segment_dist2(p, q, b, c))
    best = min(best, segment_segment_dist2(p, q, c, a))
    return best
