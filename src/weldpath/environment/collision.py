"""Exact mesh-mesh collision and distance between a placed gun and the workpiece (coal).

A thin wrapper over coal (the successor of hpp-fcl, BSD-3-Clause; ``pip install
weldpath[gun]``): bounding-volume hierarchies (OBB + RSS) of triangle soups, built once, then
queried for many poses. Every triangle keeps where it came from (the workpiece mesh file, or
the gun part), so a collision names both.

Why coal and not python-fcl: both give the same distances (measured to 0.0 mm on biw), and
python-fcl installs in 28 MB against coal's 316 MB, but only coal's collision query takes a
security margin ("closer than d"), which answers the clearance test in 10-60 us where a
distance query takes about 300 us (BENCHMARKS.md, "Gun"). So coal is an optional extra.

Distances are unsigned: 0 when the meshes touch or intersect (coal gives no penetration depth
between two meshes). A workpiece piece wholly inside a closed gun part (no triangles crossing)
is not seen; gun parts are far larger than the gaps they must clear, so this does not arise at
weld poses, and a moving gun would cross the piece's triangles first.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from weldpath.errors import MissingDependencyError

__all__ = [
    "Collider",
    "Hits",
    "TriangleSet",
    "cut_ball",
    "require_coal",
]


def require_coal() -> Any:
    """The coal module, or :class:`MissingDependencyError` saying how to install it."""
    try:
        import coal
    except ImportError:
        raise MissingDependencyError(
            "the gun check needs the coal collision library: pip install 'weldpath[gun]' "
            "(or pip install coal)"
        ) from None
    return coal


def _bvh(triangles: np.ndarray) -> Any:
    coal = require_coal()
    v = np.ascontiguousarray(triangles.reshape(-1, 3), dtype=np.float64)
    f = np.arange(len(v), dtype=np.int64).reshape(-1, 3)
    m = coal.BVHModelOBBRSS()
    m.beginModel(len(f), len(v))
    m.addVertices(v)
    m.addTriangles(f)
    m.endModel()
    return m


@dataclass(frozen=True, eq=False)
class TriangleSet:
    """Triangles (m, 3, 3) mm with a label per triangle (``label[i]`` indexes ``names``) and
    their BVH, built once."""

    triangles: np.ndarray
    label: np.ndarray
    names: tuple[str, ...]
    bvh: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "bvh", _bvh(self.triangles) if len(self.triangles) else None)

    @property
    def empty(self) -> bool:
        return len(self.triangles) == 0

    def name_of(self, triangle: int) -> str:
        return self.names[int(self.label[triangle])]


@dataclass(frozen=True)
class Hits:
    """Per pose: ``hit`` (closer than the margin), the moving set's triangle and the fixed
    set's triangle of the first contact (-1 where no hit), and coal's lower bound on the
    distance (0 where the meshes may touch)."""

    hit: np.ndarray
    moving_triangle: np.ndarray
    fixed_triangle: np.ndarray
    lower_bound: np.ndarray


def _transform(pose: np.ndarray) -> Any:
    coal = require_coal()
    return coal.Transform3s(np.ascontiguousarray(pose[:3, :3]), np.ascontiguousarray(pose[:3, 3]))


class Collider:
    """Queries between a moving triangle set placed at poses (4x4, e.g. a gun in its TCP
    frame) and a fixed one (the workpiece, in the part frame)."""

    #: How many of its :meth:`local` colliders a collider keeps (the first made is dropped
    #: first): the same weld's neighbourhood is asked for by every move checked there (the 13
    #: approach candidates, each leg from and to the weld, the closing check, the check), and
    #: each time its ball cut and its BVH were built again (a C-gun plan of five welds: 109
    #: builds for 10 distinct neighbourhoods, 0.6 s of 7 s). Bounded, since a neighbourhood
    #: on a car body holds thousands of triangles.
    LOCAL_CACHE = 16

    def __init__(self, fixed: TriangleSet) -> None:
        coal = require_coal()
        self.fixed = fixed
        self._locals: dict[tuple[float, ...], Collider] = {}
        self._identity = coal.Transform3s()
        self._lo = fixed.triangles.min(axis=1) if len(fixed.triangles) else np.zeros((0, 3))
        self._hi = fixed.triangles.max(axis=1) if len(fixed.triangles) else np.zeros((0, 3))

    @classmethod
    def of_workpiece(
        cls, triangles: np.ndarray, mesh_index: np.ndarray | None, names: Sequence[str]
    ) -> Collider:
        """A collider over workpiece triangles; ``mesh_index`` says which of ``names`` (the
        input mesh files) each came from."""
        label = np.zeros(len(triangles), dtype=np.int32) if mesh_index is None else mesh_index
        return cls(TriangleSet(np.asarray(triangles, np.float64), label, tuple(names)))

    def collide(self, moving: TriangleSet, poses: np.ndarray, margin: float) -> Hits:
        """Which poses bring ``moving`` closer than ``margin`` mm to the fixed set (touching
        counts at ``margin = 0``)."""
        coal = require_coal()
        n = len(poses)
        hit = np.zeros(n, dtype=bool)
        mt = np.full(n, -1, dtype=np.int64)
        ft = np.full(n, -1, dtype=np.int64)
        lb = np.full(n, np.inf)
        if moving.empty or self.fixed.empty:
            return Hits(hit, mt, ft, lb)
        req = coal.CollisionRequest()
        req.security_margin = float(margin)
        req.num_max_contacts = 1
        res = coal.CollisionResult()
        for i in range(n):
            res.clear()
            if coal.collide(
                moving.bvh, _transform(poses[i]), self.fixed.bvh, self._identity, req, res
            ):
                hit[i] = True
                c = res.getContact(0)
                mt[i], ft[i] = c.b1, c.b2
            lb[i] = max(0.0, res.distance_lower_bound + margin)
        return Hits(hit, mt, ft, lb)

    def distance(
        self, moving: TriangleSet, poses: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per pose: the exact (unsigned) distance, mm (0 on contact), and the nearest
        triangles of ``moving`` and of the fixed set; ``inf`` and -1 for an empty set."""
        coal = require_coal()
        n = len(poses)
        d = np.full(n, np.inf)
        mt = np.full(n, -1, dtype=np.int64)
        ft = np.full(n, -1, dtype=np.int64)
        if moving.empty or self.fixed.empty:
            return d, mt, ft
        req = coal.DistanceRequest()
        res = coal.DistanceResult()
        for i in range(n):
            res.clear()
            d[i] = max(
                0.0,
                coal.distance(
                    moving.bvh, _transform(poses[i]), self.fixed.bvh, self._identity, req, res
                ),
            )
            mt[i], ft[i] = res.b1, res.b2
        return d, mt, ft

    def part_distances(self, parts: Sequence[TriangleSet], poses: np.ndarray) -> np.ndarray:
        """(n_poses, n_parts) distances, mm, of each part placed at each pose."""
        return (
            np.column_stack([self.distance(p, poses)[0] for p in parts])
            if parts
            else (np.zeros((len(poses), 0)))
        )

    def near(self, centre: np.ndarray, radius: float) -> np.ndarray:
        """Indices of the fixed triangles within ``radius`` of ``centre`` (exact
        point-triangle distance after a bounding-box filter)."""
        tri = self.fixed.triangles
        c = np.asarray(centre, dtype=np.float64)
        sel = np.flatnonzero(((self._lo <= c + radius) & (self._hi >= c - radius)).all(axis=1))
        if len(sel) == 0:
            return sel
        d = _point_triangle_distance(tri[sel], c)
        return sel[d <= radius]

    def local(
        self, centre: np.ndarray, radius: float, exempt: float = 0.0, max_edge: float = 1.0
    ) -> Collider:
        """A collider over the fixed triangles within ``radius`` of ``centre``, with the ball
        of radius ``exempt`` round ``centre`` cut out (:func:`cut_ball`); the same arguments
        give the same (kept, read-only) collider, :data:`LOCAL_CACHE` of them at a time."""
        c = np.asarray(centre, dtype=np.float64).reshape(3)
        key = (*c.tolist(), float(radius), float(exempt), float(max_edge))
        kept = self._locals.get(key)
        if kept is not None:
            return kept
        idx = self.near(c, radius)
        tri, lab = self.fixed.triangles[idx], self.fixed.label[idx]
        if exempt > 0 and len(tri):
            tri, lab = cut_ball(tri, lab, c, exempt, max_edge)
        made = Collider(TriangleSet(tri, lab, self.fixed.names))
        if len(self._locals) >= self.LOCAL_CACHE:
            with contextlib.suppress(StopIteration, KeyError, RuntimeError):  # (threads)
                del self._locals[next(iter(self._locals))]
        self._locals[key] = made
        return made


def _point_triangle_distance(tri: np.ndarray, p: np.ndarray) -> np.ndarray:
    import trimesh

    closest = trimesh.triangles.closest_point(tri, np.repeat(p[None], len(tri), axis=0))
    return np.sqrt(((closest - p) ** 2).sum(axis=1))


# -- the exempt ball, cut out of the workpiece ------------------------------------------------


def _split(poly: list[np.ndarray], n: np.ndarray, c: float) -> tuple[list, list]:
    """Sutherland-Hodgman: the parts of convex polygon ``poly`` with ``n @ x <= c`` and
    ``>= c``."""
    inside, outside = [], []
    k = len(poly)
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        da, db = float(n @ a) - c, float(n @ b) - c
        if da <= 0:
            inside.append(a)
        if da >= 0:
            outside.append(a)
        if (da < 0 < db) or (db < 0 < da):
            x = a + (b - a) * (da / (da - db))
            inside.append(x)
            outside.append(x)
    return inside, outside


def _fan(poly: list[np.ndarray]) -> list[np.ndarray]:
    return [np.array([poly[0], poly[i], poly[i + 1]]) for i in range(1, len(poly) - 1)]


def subdivide(t: np.ndarray, max_edge: float) -> np.ndarray:
    """Triangle ``t`` (3, 3) split into ``n * n`` similar triangles with edges of at most
    ``max_edge`` (a barycentric grid)."""
    longest = float(
        max(np.linalg.norm(t[1] - t[0]), np.linalg.norm(t[2] - t[1]), np.linalg.norm(t[0] - t[2]))
    )
    n = max(1, math.ceil(longest / max_edge))
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    keep = i + j < n
    i, j = i[keep], j[keep]
    e1, e2 = (t[1] - t[0]) / n, (t[2] - t[0]) / n

    def at(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return t[0] + a[:, None] * e1 + b[:, None] * e2

    up = np.stack([at(i, j), at(i + 1, j), at(i, j + 1)], axis=1)
    k = i + j < n - 1
    down = np.stack([at(i[k] + 1, j[k]), at(i[k] + 1, j[k] + 1), at(i[k], j[k] + 1)], axis=1)
    return np.concatenate([up, down])


def cut_ball(
    triangles: np.ndarray,
    label: np.ndarray,
    centre: np.ndarray,
    radius: float,
    max_edge: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The triangles with the ball (``centre``, ``radius``) cut out, conservatively: every
    point farther than ``radius`` from ``centre`` stays covered, and what is kept lies at least
    ``radius - max_edge`` from it. Triangles that reach into the ball are split by the six
    planes of its bounding cube; the pieces outside the cube stay whole, the piece inside is
    subdivided to edges of at most ``max_edge`` mm and its sub-triangles wholly inside the ball
    are dropped."""
    c = np.asarray(centre, dtype=np.float64)
    d = _point_triangle_distance(triangles, c)
    keep_t, keep_l = [triangles[d >= radius]], [label[d >= radius]]
    planes = [(np.eye(3)[k], s) for k in range(3) for s in (1.0, -1.0)]
    for t, lab in zip(triangles[d < radius], label[d < radius]):
        pieces: list[np.ndarray] = []
        poly = list(t)
        for axis, sign in planes:
            n = axis * sign
            inner, outer = _split(poly, n, float(n @ c) + radius)
            if len(outer) >= 3:
                pieces += _fan(outer)
            poly = inner
            if len(poly) < 3:
                break
        if len(poly) >= 3:
            st = np.concatenate([subdivide(f, max_edge) for f in _fan(poly)])
            outside = (np.linalg.norm(st - c, axis=2) > radius).any(axis=1)
            pieces += list(st[outside])
        if pieces:
            arr = np.array(pieces)
            # drop slivers of zero area from the clipping
            area = np.linalg.norm(np.cross(arr[:, 1] - arr[:, 0], arr[:, 2] - arr[:, 0]), axis=1)
            arr = arr[area > 1e-12]
            keep_t.append(arr)
            keep_l.append(np.full(len(arr), lab, dtype=label.dtype))
    return np.concatenate(keep_t), np.concatenate(keep_l)
