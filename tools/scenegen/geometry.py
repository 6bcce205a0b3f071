"""Mesh primitives of the data scenes' generator, on top of the package's grid builder.

:class:`weldpath.scenes.geometry.MeshBuilder` (used at run time by the ``biw`` scene) stitches
equal-length cross-lines into quad grids. The ``paper`` part also needs ribbons and lofts
between polylines of different point counts, and the ``fixture`` closed boxes and solids; this
subclass adds them.
"""

from __future__ import annotations

import itertools

import numpy as np
import trimesh
from numpy.typing import ArrayLike

from weldpath.scenes.geometry import FloatArray, unit
from weldpath.scenes.geometry import MeshBuilder as GridBuilder

__all__ = ["MeshBuilder", "frame_transform", "resample", "unit"]


def _cumulative(line: FloatArray) -> FloatArray:
    """Arc length at each point of ``line``, normalised to [0, 1]."""
    steps = np.linalg.norm(np.diff(line, axis=0), axis=1)
    total = np.concatenate([[0.0], np.cumsum(steps)])
    return total / total[-1]


def resample(line: FloatArray, count: int) -> FloatArray:
    """Resample a polyline at ``count`` points evenly spaced in arc length; ends kept exactly."""
    param = _cumulative(line)
    target = np.linspace(0.0, 1.0, count)
    out = np.column_stack([np.interp(target, param, line[:, k]) for k in range(3)])
    out[0], out[-1] = line[0], line[-1]
    return out


class MeshBuilder(GridBuilder):
    """:class:`weldpath.scenes.geometry.MeshBuilder` plus ribbons, lofts, boxes and solids."""

    def ribbon(self, first: ArrayLike, second: ArrayLike) -> None:
        """Stitch two polylines of any point counts with one row of triangles (by arc length)."""
        line_a, line_b = np.asarray(first, float), np.asarray(second, float)
        s_a, s_b = _cumulative(line_a), _cumulative(line_b)
        i = j = 0
        faces = []
        n_a = len(line_a)
        while i < n_a - 1 or j < len(line_b) - 1:
            advance_a = j == len(line_b) - 1 or (i < n_a - 1 and s_a[i + 1] <= s_b[j + 1])
            if advance_a:
                faces.append((i, i + 1, n_a + j))
                i += 1
            else:
                faces.append((i, n_a + j + 1, n_a + j))
                j += 1
        self.add(np.concatenate([line_a, line_b]), np.array(faces))

    def loft(self, first: FloatArray, second: FloatArray, rows: int) -> None:
        """Fill between two polylines with ``rows`` rows; the end polylines are kept exactly."""
        count = max(len(first), len(second))
        a, b = resample(first, count), resample(second, count)
        weights = np.linspace(0.0, 1.0, rows + 1)
        inner = [(1 - w) * a + w * b for w in weights[1:-1]]
        lines = [first, *inner, second]
        for lower, upper in itertools.pairwise(lines):
            if len(lower) == len(upper):
                self.grid([lower, upper])
            else:
                self.ribbon(lower, upper)

    def box(self, extents: ArrayLike, transform: ArrayLike) -> None:
        """Add a closed box of ``extents`` (3,) placed by the 4x4 ``transform``."""
        solid = trimesh.creation.box(extents=extents, transform=transform)
        self.add(solid.vertices, solid.faces)

    def solid(self, mesh: trimesh.Trimesh) -> None:
        """Add any closed mesh (a pin, a prism) as it is."""
        self.add(mesh.vertices, mesh.faces)


def frame_transform(origin: ArrayLike, x_axis: ArrayLike, y_axis: ArrayLike) -> FloatArray:
    """4x4 transform whose local x, y axes are ``x_axis`` and ``y_axis`` (orthonormalised)."""
    x = unit(x_axis)
    y_in = np.asarray(y_axis, float)
    y = unit(y_in - np.dot(y_in, x) * x)
    transform = np.eye(4)
    transform[:3, 0], transform[:3, 1], transform[:3, 2] = x, y, np.cross(x, y)
    transform[:3, 3] = origin
    return transform
