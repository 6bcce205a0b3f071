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


@njit(cache=True)
def mark_sealed(flags: np.ndarray, labels: np.ndarray, outside: np.ndarray) -> int:
    """Set SEALED on free cells whose component label is not in ``outside`` (bool per label).

    Returns the number of sealed cells.
    """
    n = 0
    fl = flags.reshape(flags.size)
    lb = labels.reshape(labels.size)
    for idx in range(fl.size):
        if fl[idx] & OBSTACLE:
            continue
        if not outside[lb[idx]]:
            fl[idx] |= SEALED
            n += 1
    return n
