"""Exact clearance of points and segments against the workpiece triangles.

Triangles are bucketed in a coarse uniform grid: each triangle is registered in every bucket
its bounding box grown by ``radius`` overlaps. A point within ``radius`` of a triangle therefore
lies in a bucket holding that triangle, so a segment query only walks the buckets the segment
passes through (3D DDA, Amanatides & Woo 1987) and tests their triangles exactly. Each triangle
is tested at most once per query (a per-query stamp), and one whose bounding sphere cannot come
closer than the best distance so far is skipped before the exact segment-triangle distance.

This is the only bucket walk in weldpath: the segment rule of :mod:`weldpath.environment.motion`,
the planners, the shortcut and the plan checker all query it. :meth:`ClearanceChecker.for_radius`
re-buckets the same triangles for a smaller query radius (the planners use buckets about one cell
wide, registered only as far as the clearance reaches).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numba import njit

from weldpath.environment.geometry import point_triangle_dist2, segment_triangle_dist2
from weldpath.util.jit import hot


class BucketedMesh(NamedTuple):
    """The triangles bucketed for exact distance queries, as the Numba kernels take them
    (:attr:`ClearanceChecker.mesh`; fields read by name inside ``@njit`` code)."""

    tris: np.ndarray  #: (m, 3, 3) triangles, mm
    centres: np.ndarray  #: (m, 3) bounding-sphere centres
    radii: np.ndarray  #: (m,) bounding-sphere radii
    start: np.ndarray  #: (buckets + 1,) int64: bucket b holds ``items[start[b]:start[b + 1]]``
    items: np.ndarray  #: int32 triangle indices, bucket by bucket
    bmin: np.ndarray  #: (3,) corner of the bucket grid
    bsize: float  #: bucket edge, mm
    dims: np.ndarray  #: (3,) int64 buckets per axis
    cap2: float  #: squared registration radius: distances beyond it are reported as it
    seen: np.ndarray  #: (m,) int64 stamp of the last query that tested each triangle
    stamp: np.ndarray  #: (1,) int64 query counter


@njit(cache=True)
def _bucket_ranges(
    tris: np.ndarray, bmin: np.ndarray, bsize: float, dims: np.ndarray, radius: float
) -> np.ndarray:
    out = np.empty((tris.shape[0], 6), dtype=np.int64)
    for t in range(tris.shape[0]):
        for ax in range(3):
            mn = min(tris[t, 0, ax], tris[t, 1, ax], tris[t, 2, ax]) - radius
            mx = max(tris[t, 0, ax], tris[t, 1, ax], tris[t, 2, ax]) + radius
            out[t, ax] = min(max(int(np.floor((mn - bmin[ax]) / bsize)), 0), dims[ax] - 1)
            out[t, 3 + ax] = min(max(int(np.floor((mx - bmin[ax]) / bsize)), 0), dims[ax] - 1)
    return out


@njit(cache=True)
def _build_buckets(ranges: np.ndarray, dims: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    nb = dims[0] * dims[1] * dims[2]
    count = np.zeros(nb + 1, dtype=np.int64)
    for t in range(ranges.shape[0]):
        for i in range(ranges[t, 0], ranges[t, 3] + 1):
            for j in range(ranges[t, 1], ranges[t, 4] + 1):
                for k in range(ranges[t, 2], ranges[t, 5] + 1):
                    count[(i * dims[1] + j) * dims[2] + k + 1] += 1
    start = np.cumsum(count)
    fill = start[:-1].copy()
    items = np.empty(start[-1], dtype=np.int32)
    for t in range(ranges.shape[0]):
        for i in range(ranges[t, 0], ranges[t, 3] + 1):
            for j in range(ranges[t, 1], ranges[t, 4] + 1):
                for k in range(ranges[t, 2], ranges[t, 5] + 1):
                    b = (i * dims[1] + j) * dims[2] + k
                    items[fill[b]] = t
                    fill[b] += 1
    return start, items


@njit(cache=True, inline="always")
def _walk(
    p: np.ndarray,
    q: np.ndarray,
    stop2: float,
    best: float,
    mesh: BucketedMesh,
) -> float:
    """``min(best, d2)`` over the triangles of the buckets segment ``pq`` crosses; returns as
    soon as the running minimum drops below ``stop2``."""
    tris, centres, radii, start, items = mesh.tris, mesh.centres, mesh.radii, mesh.start, mesh.items
    bmin, bsize, dims, seen, stamp = mesh.bmin, mesh.bsize, mesh.dims, mesh.seen, mesh.stamp
    stamp[0] += 1
    token = stamp[0]
    dx, dy, dz = q[0] - p[0], q[1] - p[1], q[2] - p[2]
    dd = dx * dx + dy * dy + dz * dz
    d = (dx, dy, dz)
    reach0 = math.sqrt(best)
    t0, t1 = 0.0, 1.0
    for ax in range(3):  # clip to the bucket box (slab method)
        lo = bmin[ax]
        hi = bmin[ax] + dims[ax] * bsize
        if abs(d[ax]) < 1e-15:
            if p[ax] < lo or p[ax] > hi:
                return best
        else:
            ta = (lo - p[ax]) / d[ax]
            tb = (hi - p[ax]) / d[ax]
            if ta > tb:
                ta, tb = tb, ta
            t0 = max(t0, ta)
            t1 = min(t1, tb)
    if t0 > t1:
        return best
    ci = np.empty(3, dtype=np.int64)
    step = np.empty(3, dtype=np.int64)
    tmax = np.empty(3)
    tdelta = np.empty(3)
    for ax in range(3):
        c = int(np.floor((p[ax] + t0 * d[ax] - bmin[ax]) / bsize))
        ci[ax] = min(max(c, 0), dims[ax] - 1)
        if d[ax] > 0:
            step[ax] = 1
            tmax[ax] = (bmin[ax] + (ci[ax] + 1) * bsize - p[ax]) / d[ax]
            tdelta[ax] = bsize / d[ax]
        elif d[ax] < 0:
            step[ax] = -1
            tmax[ax] = (bmin[ax] + ci[ax] * bsize - p[ax]) / d[ax]
            tdelta[ax] = -bsize / d[ax]
        else:
            step[ax] = 0
            tmax[ax] = np.inf
            tdelta[ax] = np.inf
    while True:
        b = (ci[0] * dims[1] + ci[1]) * dims[2] + ci[2]
        for s in range(start[b], start[b + 1]):
            t = items[s]
            if seen[t] == token:
                continue
            seen[t] = token
            # bounding sphere against the segment: skip if it cannot beat the best so far
            cx, cy, cz = centres[t, 0] - p[0], centres[t, 1] - p[1], centres[t, 2] - p[2]
            u = (cx * dx + cy * dy + cz * dz) / dd if dd > 0.0 else 0.0
            u = min(max(u, 0.0), 1.0)
            ex, ey, ez = cx - u * dx, cy - u * dy, cz - u * dz
            reach = reach0 + radii[t] + 1e-9
            if ex * ex + ey * ey + ez * ez >= reach * reach:
                continue
            d2 = segment_triangle_dist2(p, q, tris[t])
            if d2 < best:
                best = d2
                if best < stop2:
                    return best
                reach0 = math.sqrt(best)
        ax = 0
        if tmax[1] < tmax[ax]:
            ax = 1
        if tmax[2] < tmax[ax]:
            ax = 2
        if tmax[ax] > t1:
            break
        ci[ax] += step[ax]
        if ci[ax] < 0 or ci[ax] >= dims[ax]:
            break
        tmax[ax] += tdelta[ax]
    return best


@njit(cache=True)
def segment_min_dist2(p: np.ndarray, q: np.ndarray, stop2: float, mesh: BucketedMesh) -> float:
    """Smallest squared distance from segment ``pq`` to the triangles of ``mesh``, capped at
    ``mesh.cap2`` (the squared registration radius). Returns early once a value below ``stop2``
    is found."""
    return _walk(p, q, stop2, mesh.cap2, mesh)


@njit(cache=True, inline="always")
def segment_closer(p: np.ndarray, q: np.ndarray, thr2: float, mesh: BucketedMesh) -> float:
    """A value below ``thr2`` (the squared distance of the first triangle found closer than
    ``sqrt(thr2)``, an upper bound of the minimum) iff some triangle comes that close to segment
    ``pq``; ``min(thr2, mesh.cap2)`` otherwise. The cheapest question the walk answers:
    triangles are only tested against ``thr2``. Exact for ``thr2 <= mesh.cap2``."""
    return _walk(p, q, thr2, min(thr2, mesh.cap2), mesh)


@hot
def bucket_min_dist2(p: np.ndarray, mesh: BucketedMesh) -> float:
    """:func:`point_min_dist2` compiled without reference counts, for the inner loops of
    kernels (the escape flood of :mod:`weldpath.environment.relaxed`: with them its floods on
    biw-closed 300 took 3.97 s instead of 2.75 s)."""
    best = mesh.cap2
    dims = mesh.dims
    b = 0
    for ax in range(3):
        c = int(np.floor((p[ax] - mesh.bmin[ax]) / mesh.bsize))
        if c < 0 or c >= dims[ax]:
            return best
        b = b * dims[ax] + c
    tris, items = mesh.tris, mesh.items
    for s in range(mesh.start[b], mesh.start[b + 1]):
        t = tris[items[s]]
        best = min(best, point_triangle_dist2(p, t[0], t[1], t[2]))
    return best


@njit(cache=True)
def point_min_dist2(p: np.ndarray, mesh: BucketedMesh) -> float:
    """Smallest squared distance from point ``p`` to the triangles of ``mesh``, capped at
    ``mesh.cap2``."""
    return bucket_min_dist2(p, mesh)


@njit(cache=True)
def _polyline_min_dist2(pts: np.ndarray, stop2: float, mesh: BucketedMesh) -> np.ndarray:
    out = np.empty(max(pts.shape[0] - 1, 0))
    for i in range(pts.shape[0] - 1):
        out[i] = _walk(pts[i], pts[i + 1], stop2, mesh.cap2, mesh)
    return out


@dataclass(frozen=True)
class ClearanceChecker:
    """Exact distance queries of points and segments against the workpiece triangles.

    Distances are exact up to ``radius``; anything farther is reported as ``radius`` (the
    triangles are only registered that far out). Pass :attr:`mesh` to the Numba kernels
    (:func:`segment_min_dist2`, :func:`segment_closer`, the segment rule of
    :mod:`weldpath.environment.motion`) from other compiled code.
    """

    triangles: np.ndarray  #: (m, 3, 3)
    radius: float
    bmin: np.ndarray
    bsize: float
    dims: np.ndarray
    start: np.ndarray
    items: np.ndarray
    centres: np.ndarray  #: (m, 3) bounding-sphere centres
    radii: np.ndarray  #: (m,) bounding-sphere radii
    seen: np.ndarray  #: (m,) int64 stamp of the last query that tested each triangle
    stamp: np.ndarray  #: (1,) int64 query counter
    _rebucketed: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def build(
        cls,
        triangles: np.ndarray,
        radius: float,
        bucket_size: float | None = None,
        max_buckets: int = 4_000_000,
    ) -> ClearanceChecker:
        """Bucket ``triangles`` (m, 3, 3) for queries up to ``radius`` mm (m may be 0: then
        every distance is ``radius``)."""
        tri = np.ascontiguousarray(triangles, dtype=np.float64).reshape(-1, 3, 3)
        radius = float(max(radius, 1e-6))
        m = tri.shape[0]
        if m == 0:
            return cls(
                tri,
                radius,
                np.zeros(3),
                1.0,
                np.ones(3, dtype=np.int64),
                np.zeros(2, dtype=np.int64),
                np.zeros(0, dtype=np.int32),
                np.zeros((0, 3)),
                np.zeros(0),
                np.zeros(0, dtype=np.int64),
                np.zeros(1, dtype=np.int64),
            )
        pts = tri.reshape(-1, 3)
        lo = pts.min(axis=0) - radius - 1e-6
        hi = pts.max(axis=0) + radius + 1e-6
        extent = hi - lo
        if bucket_size is None:
            edge = np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1)
            bucket_size = max(2.0 * radius, float(np.median(edge)), 1.0)
        bsize = float(bucket_size)
        while math.prod(np.maximum(1, np.ceil(extent / bsize)).astype(int)) > max_buckets:
            bsize *= 1.5
        dims = np.maximum(1, np.ceil(extent / bsize)).astype(np.int64)
        ranges = _bucket_ranges(tri, lo, bsize, dims, radius)
        start, items = _build_buckets(ranges, dims)
        tlo, thi = tri.min(axis=1), tri.max(axis=1)
        centres = np.ascontiguousarray((tlo + thi) / 2)
        radii = np.linalg.norm(tri - centres[:, None, :], axis=2).max(axis=1)
        return cls(
            tri,
            radius,
            lo,
            bsize,
            dims,
            start,
            items,
            centres,
            radii,
            np.zeros(m, dtype=np.int64),
            np.zeros(1, dtype=np.int64),
        )

    def for_radius(self, radius: float, bucket_size: float) -> ClearanceChecker:
        """The same triangles bucketed for queries up to ``radius`` in buckets of
        ``bucket_size`` mm: built once and kept with this checker."""
        key = (float(radius), float(bucket_size))
        hit = self._rebucketed.get(key)
        if hit is None:
            hit = ClearanceChecker.build(self.triangles, key[0], bucket_size=key[1])
            self._rebucketed[key] = hit
        return hit

    @cached_property
    def mesh(self) -> BucketedMesh:
        """The arrays of this checker as the Numba kernels take them."""
        return BucketedMesh(
            self.triangles,
            self.centres,
            self.radii,
            self.start,
            self.items,
            self.bmin,
            self.bsize,
            self.dims,
            self.radius * self.radius,
            self.seen,
            self.stamp,
        )

    def point_distance(self, points: np.ndarray) -> np.ndarray:
        """(n,) distance of each point (n, 3) to the mesh, capped at ``radius``."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        mesh = self.mesh
        return np.sqrt(np.array([point_min_dist2(p, mesh) for p in pts]))

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Exact distance from segment ``ab`` to the mesh, capped at ``radius``."""
        d2 = segment_min_dist2(
            np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64), -1.0, self.mesh
        )
        return math.sqrt(d2)

    def segment_clear(self, a: np.ndarray, b: np.ndarray, clearance: float) -> bool:
        """True if every point of segment ``ab`` is at least ``clearance`` from the mesh."""
        c2 = clearance * clearance
        d2 = segment_closer(
            np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64), c2, self.mesh
        )
        return d2 >= c2

    def polyline_distances(self, points: np.ndarray) -> np.ndarray:
        """(k-1,) exact distance of each segment of the polyline (k, 3), capped at ``radius``."""
        pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        return np.sqrt(_polyline_min_dist2(pts, -1.0, self.mesh))

    def polyline_clearance(self, points: np.ndarray) -> float:
        """Smallest distance from any point of the polyline to the mesh (capped at radius)."""
        d = self.polyline_distances(points)
        if d.size == 0:
            return float(self.point_distance(points)[0]) if len(points) else self.radius
        return float(d.min())
