"""Label voxel cells as obstacles, per triangle (paper section 3, steps 2-3).

Each triangle visits only the cells inside its bounding box grown by the band radius, so the
cost is proportional to the surface area, never to all cells x all triangles.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from weldpath.environment.geometry import paper_rule_distance, point_triangle_dist2

#: Cell flag bits (one uint8 per cell).
OBSTACLE = np.uint8(1)  #: the torch may not stand on this cell centre
NEAR = np.uint8(2)  #: free, but a grid edge touching it must be checked exactly against the mesh
SEALED = np.uint8(4)  #: free, but not connected to the outside of the part (inside a solid)
BLOCKED = np.uint8(OBSTACLE | SEALED)


@njit(cache=True)
def label_cells(
    triangles: np.ndarray,
    flags: np.ndarray,
    origin: np.ndarray,
    cell: float,
    clearance: float,
    band: float,
    paper_rule: bool,
) -> None:
    """Set OBSTACLE and NEAR bits in ``flags`` (nx, ny, nz) uint8, in place.

    A cell centre is an obstacle when, for some triangle, ``paper_rule`` is False and the true
    point-to-triangle distance is below ``clearance``, or ``paper_rule`` is True and its
    projection falls inside the triangle with perpendicular distance below ``clearance``.
    It is NEAR when it is free and its true distance to the mesh is below ``band``.
    """
    nx, ny, nz = flags.shape
    r2 = clearance * clearance
    band2 = band * band
    p = np.empty(3)
    for t in range(triangles.shape[0]):
        tri = triangles[t]
        lo = np.empty(3, dtype=np.int64)
        hi = np.empty(3, dtype=np.int64)
        dims = (nx, ny, nz)
        for ax in range(3):
            mn = min(tri[0, ax], tri[1, ax], tri[2, ax]) - band
            mx = max(tri[0, ax], tri[1, ax], tri[2, ax]) + band
            lo[ax] = max(0, int(np.ceil((mn - origin[ax]) / cell)))
            hi[ax] = min(dims[ax] - 1, int(np.floor((mx - origin[ax]) / cell)))
        for i in range(lo[0], hi[0] + 1):
            p[0] = origin[0] + i * cell
            for j in range(lo[1], hi[1] + 1):
                p[1] = origin[1] + j * cell
                for k in range(lo[2], hi[2] + 1):
                    f = flags[i, j, k]
                    if f & OBSTACLE:
                        continue
                    p[2] = origin[2] + k * cell
                    d2 = point_triangle_dist2(p, tri[0], tri[1], tri[2])
                    if d2 >= band2:
                        continue
                    if paper_rule:
                        if paper_rule_distance(p, tri[0], tri[1], tri[2]) < clearance:
                            flags[i, j, k] = OBSTACLE
                        else:
                            flags[i, j, k] = f | NEAR
                    elif d2 < r2:
                        flags[i, j, k] = OBSTACLE
                    else:
                        flags[i, j, k] = f | NEAR


@njit(cache=True, inline="always")
def _find(parent: np.ndarray, x: int) -> int:
    while parent[x] != x:
        parent[x] = parent[parent[x]]  # (path halving)
        x = parent[x]
    return x


@njit(cache=True)
def _runs(flags: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The runs of free cells along z: per row ``(i, j)`` (flat ``i * ny + j``) the slice
    ``ptr[row]:ptr[row + 1]`` of ``k0``, ``k1`` (first and last cell of each run)."""
    nx, ny, nz = flags.shape
    ptr = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(nx):  # (counted first: the arrays are made once)
        for j in range(ny):
            n = 0
            prev = False
            for k in range(nz):
                free = (flags[i, j, k] & OBSTACLE) == 0
                if free and not prev:
                    n += 1
                prev = free
            ptr[i * ny + j + 1] = n
    for r in range(nx * ny):
        ptr[r + 1] += ptr[r]
    k0 = np.empty(ptr[-1], dtype=np.int32)
    k1 = np.empty(ptr[-1], dtype=np.int32)
    for i in range(nx):
        for j in range(ny):
            m = ptr[i * ny + j]
            k = 0
            while k < nz:
                if flags[i, j, k] & OBSTACLE:
                    k += 1
                    continue
                k0[m] = k
                while k < nz and (flags[i, j, k] & OBSTACLE) == 0:
                    k += 1
                k1[m] = k - 1
                m += 1
    return ptr, k0, k1


@njit(cache=True)
def _join_rows(
    parent: np.ndarray, k0: np.ndarray, k1: np.ndarray, a0: int, a1: int, b0: int, b1: int
) -> None:
    """Union the runs ``[a0, a1)`` of one row with the runs ``[b0, b1)`` of a neighbouring row
    that share a z (face neighbours): a merge of the two sorted lists."""
    a, b = a0, b0
    while a < a1 and b < b1:
        if k1[a] >= k0[b] and k1[b] >= k0[a]:
            ra, rb = _find(parent, a), _find(parent, b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
        if k1[a] < k1[b]:
            a += 1
        else:
            b += 1


@njit(cache=True)
def mark_sealed(flags: np.ndarray) -> int:
    """Set SEALED on the free cells of ``flags`` (nx, ny, nz) that no 6-connected path of free
    cells joins to the grid's boundary; returns their number.

    The free cells' runs along z (contiguous in memory) are the nodes of a union-find; runs
    of face-neighbouring rows that share a z are joined, row by row in memory order. Runs in
    a set with one on the boundary are outside; the cells of the others are sealed. The
    result is the 6-connected component labelling's, with a few words per run instead of an
    int32 label per cell (scipy's labelling: 2.0 s and 5 bytes per cell on biw's 91.5 M
    cells, in about 0.9 M runs)."""
    nx, ny, nz = flags.shape
    ptr, k0, k1 = _runs(flags)
    parent = np.arange(len(k0))
    for i in range(nx):
        for j in range(ny):
            r = i * ny + j
            if i > 0:
                _join_rows(parent, k0, k1, ptr[r], ptr[r + 1], ptr[r - ny], ptr[r - ny + 1])
            if j > 0:
                _join_rows(parent, k0, k1, ptr[r], ptr[r + 1], ptr[r - 1], ptr[r])
    outside = np.zeros(len(k0), dtype=np.bool_)
    for i in range(nx):
        for j in range(ny):
            r = i * ny + j
            edge = i == 0 or i == nx - 1 or j == 0 or j == ny - 1
            for m in range(ptr[r], ptr[r + 1]):
                if edge or k0[m] == 0 or k1[m] == nz - 1:
                    outside[_find(parent, m)] = True
    n = 0
    for i in range(nx):
        for j in range(ny):
            r = i * ny + j
            for m in range(ptr[r], ptr[r + 1]):
                if not outside[_find(parent, m)]:
                    for k in range(k0[m], k1[m] + 1):
                        flags[i, j, k] |= SEALED
                    n += k1[m] - k0[m] + 1
    return n
