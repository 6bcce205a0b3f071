"""Mesh primitives of the generated ``biw`` scene: sheet panels as triangulated grids.

Panels are built from *cross-lines* (polylines across the panel). Consecutive cross-lines are
stitched into triangles; two panels that share a seam use the very same seam points, so the
assembled mesh is one connected surface once coincident vertices are merged.

The generator of the data scenes (``tools/scenegen``, not installed) extends
:class:`MeshBuilder` with ribbons, lofts and closed solids.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def concatenate(meshes: Sequence[trimesh.Trimesh]) -> trimesh.Trimesh:
    """``meshes`` appended into one :class:`trimesh.Trimesh` (vertices and faces, in order)."""
    mesh = trimesh.util.concatenate(list(meshes))
    if not isinstance(mesh, trimesh.Trimesh):  # trimesh types it as any Geometry
        raise TypeError(f"concatenating meshes gave a {type(mesh).__name__}")
    return mesh


def stl_bytes(mesh: trimesh.Trimesh) -> bytes:
    """``mesh`` as a binary STL file."""
    data = mesh.export(file_type="stl")
    if not isinstance(data, bytes):  # export returns str or dict for other formats
        raise TypeError(f"STL export gave a {type(data).__name__}")
    return data


def unit(vector: ArrayLike) -> FloatArray:
    """Return ``vector`` scaled to length 1."""
    array = np.asarray(vector, dtype=np.float64)
    return array / np.linalg.norm(array)


class MeshBuilder:
    """Collects triangles from panels and returns one merged :class:`trimesh.Trimesh`."""

    def __init__(self) -> None:
        self._vertices: list[FloatArray] = []
        self._faces: list[NDArray[np.int64]] = []
        self._count = 0

    def add(self, vertices: ArrayLike, faces: ArrayLike) -> None:
        """Add triangles: ``vertices`` (n, 3) and ``faces`` (m, 3) indexing into them."""
        points = np.asarray(vertices, dtype=np.float64)
        self._vertices.append(points)
        self._faces.append(np.asarray(faces, dtype=np.int64) + self._count)
        self._count += len(points)

    def grid(self, lines: Sequence[ArrayLike] | np.ndarray, keep: ArrayLike | None = None) -> None:
        """Stitch cross-lines of equal length into a quad grid (two triangles per quad).

        ``lines`` is a sequence of (points, 3) polylines or one (rows, points, 3) array.
        ``keep`` (shape (len(lines) - 1, points - 1), bool) drops the quads marked False,
        which cuts notches into a panel without changing its seams.
        """
        block = np.stack([np.asarray(line, float) for line in lines])  # (rows, cols, 3)
        rows, cols = block.shape[:2]
        index = np.arange(rows * cols).reshape(rows, cols)
        a, b = index[:-1, :-1], index[:-1, 1:]
        c, d = index[1:, :-1], index[1:, 1:]
        mask = np.ones((rows - 1, cols - 1), bool) if keep is None else np.asarray(keep, bool)
        faces = np.concatenate(
            [np.stack([a[mask], c[mask], d[mask]], 1), np.stack([a[mask], d[mask], b[mask]], 1)]
        )
        self.add(block.reshape(-1, 3), faces)

    def mesh(self, merge: bool = True) -> trimesh.Trimesh:
        """All collected triangles as one mesh.

        ``merge=True`` welds coincident vertices, which joins panels along their shared seams;
        ``merge=False`` keeps separate solids separate (each stays a closed shell).
        """
        mesh = trimesh.Trimesh(
            np.concatenate(self._vertices), np.concatenate(self._faces), process=merge
        )
        if merge:
            mesh.remove_unreferenced_vertices()
        return mesh
