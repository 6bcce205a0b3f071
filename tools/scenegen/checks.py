"""Exact clearance measurements used to verify the built-in scenes (tests, docs, generator).

This is a small, independent oracle on the triangles themselves, not the planners' voxel model:
it answers "how close does this straight segment come to the mesh?" so the scene constraints
(which legs are free, which pairs a fixture blocks) can be checked and reported.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import trimesh


def squared_distances(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Squared distance from each point (n, 3) to each triangle (m, 3, 3): shape (n, m).

    Vectorised form of the Voronoi-region test in Ericson, *Real-Time Collision Detection*, 5.1.5.
    """
    a, b, c = (tri[None, :, k, :] for k in range(3))
    p = points[:, None, :]
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.sum(ab * ap, -1), np.sum(ac * ap, -1)
    bp = p - b
    d3, d4 = np.sum(ab * bp, -1), np.sum(ac * bp, -1)
    cp = p - c
    d5, d6 = np.sum(ab * cp, -1), np.sum(ac * cp, -1)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 1.0 / (va + vb + vc)
        v_in, w_in = vb * denom, vc * denom
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    # start with the face interior, then overwrite by the edge and vertex regions
    v = v_in
    w = w_in
    region_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    region_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    region_bc = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
    v = np.where(region_ab, t_ab, v)
    w = np.where(region_ab, 0.0, w)
    v = np.where(region_ac, 0.0, v)
    w = np.where(region_ac, t_ac, w)
    v = np.where(region_bc, 1.0 - t_bc, v)
    w = np.where(region_bc, t_bc, w)
    vertex_a = (d1 <= 0) & (d2 <= 0)
    vertex_b = (d3 >= 0) & (d4 <= d3)
    vertex_c = (d6 >= 0) & (d5 <= d6)
    v = np.where(vertex_a, 0.0, np.where(vertex_b, 1.0, np.where(vertex_c, 0.0, v)))
    w = np.where(vertex_a, 0.0, np.where(vertex_b, 0.0, np.where(vertex_c, 1.0, w)))
    closest = a + v[..., None] * ab + w[..., None] * ac
    return np.sum((p - closest) ** 2, -1)


def distance_to_mesh(
    mesh: trimesh.Trimesh, points: np.ndarray, reach: float = np.inf
) -> np.ndarray:
    """Distance (n,) from each point (n, 3) to the mesh; values above ``reach`` become ``inf``.

    Triangles farther than ``reach`` from the points' bounding box are skipped, which keeps the
    check fast when only "is it closer than the clearance?" matters.
    """
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    tri = mesh.triangles
    lo, hi = points.min(0) - reach, points.max(0) + reach
    near = np.all((tri.max(1) >= lo) & (tri.min(1) <= hi), axis=1)
    tri = tri[near]
    if len(tri) == 0:
        return np.full(len(points), np.inf)
    best = np.full(len(points), np.inf)
    chunk = max(1, 2_000_000 // len(tri))
    for start in range(0, len(points), chunk):
        block = squared_distances(points[start : start + chunk], tri)
        best[start : start + chunk] = np.sqrt(block.min(axis=1))
    best[best > reach] = np.inf
    return best


def segment_clearance(
    mesh: trimesh.Trimesh,
    start: np.ndarray,
    end: np.ndarray,
    step: float = 0.5,
    reach: float = 10.0,
) -> float:
    """Smallest distance from the mesh of points sampled every ``step`` mm on a straight segment.

    Returns ``inf`` when the segment never comes within ``reach`` of the mesh. Triangles whose
    bounding sphere is farther than ``reach`` from the segment are skipped up front.
    """
    start, end = np.asarray(start, float), np.asarray(end, float)
    tri = mesh.triangles
    centre = tri.mean(axis=1)
    radius = np.linalg.norm(tri - centre[:, None, :], axis=2).max(axis=1)
    axis = end - start
    t = np.clip((centre - start) @ axis / max(float(axis @ axis), 1e-12), 0.0, 1.0)
    gap = np.linalg.norm(start + t[:, None] * axis - centre, axis=1) - radius
    near = tri[gap <= reach]
    if len(near) == 0:
        return float("inf")
    count = max(2, int(np.ceil(np.linalg.norm(axis) / step)) + 1)
    points = np.linspace(start, end, count)
    best = np.sqrt(squared_distances(points, near).min())
    return float(best) if best <= reach else float("inf")


def virtual_joints(
    mesh: trimesh.Trimesh,
    positions: np.ndarray,
    normals: np.ndarray,
    clearance: float = 5.0,
    pitch: float = 5.0,
    offset: float = 6.25,
) -> np.ndarray:
    """Approximate virtual joints (n, 3): free cell centres near ``position + offset * normal``.

    Mimics the paper's "nearest free point": the cell (centres at ``pitch * (k + 1/2)``) holding
    the offset point and its 26 neighbours are tried, nearest to the joint first, and the first
    one at least ``clearance`` from the mesh and on the torch side is taken.
    """
    grid = np.stack(np.meshgrid(*[np.arange(-1, 2)] * 3, indexing="ij"), -1).reshape(-1, 3)
    out = np.empty_like(np.asarray(positions, float))
    for k, (joint, normal) in enumerate(zip(positions, normals)):
        centre = (np.floor((joint + offset * normal) / pitch) + 0.5) * pitch
        cells = centre + pitch * grid
        cells = cells[(cells - joint) @ normal > 0]
        cells = cells[np.argsort(np.linalg.norm(cells - joint, axis=1), kind="stable")]
        free = distance_to_mesh(mesh, cells, clearance + 1.0) >= clearance
        out[k] = cells[np.argmax(free)] if free.any() else joint + offset * normal
    return out


def blocked_pairs(
    mesh: trimesh.Trimesh,
    points: np.ndarray,
    pairs: Iterable[tuple[int, int]],
    clearance: float = 5.0,
    step: float = 0.5,
) -> dict[tuple[int, int], float]:
    """Clearance of every straight segment ``points[i] -> points[j]`` closer than ``clearance``."""
    out = {}
    for i, j in pairs:
        gap = segment_clearance(mesh, points[i], points[j], step, reach=clearance)
        if gap < clearance:
            out[(i, j)] = gap
    return out


def one_waypoint_detour(
    mesh: trimesh.Trimesh,
    start: np.ndarray,
    end: np.ndarray,
    clearance: float = 5.0,
    radius: float = 25.0,
    step: float = 1.0,
) -> float:
    """Length of the shortest free two-segment path ``start -> w -> end`` found near the segment.

    Waypoints ``w`` are tried on rings (1 mm steps up to ``radius``) around the point where the
    straight segment comes closest to the mesh, shortest path first. Returns the straight length
    when the segment is already free, ``inf`` when no waypoint works. Used to show that a
    blocked leg is only *slightly* blocked.
    """
    start, end = np.asarray(start, float), np.asarray(end, float)
    straight = float(np.linalg.norm(end - start))
    if segment_clearance(mesh, start, end, step, clearance) >= clearance:
        return straight
    samples = np.linspace(start, end, max(2, int(straight / 0.5) + 1))
    worst = samples[np.argmin(distance_to_mesh(mesh, samples))]
    axis = (end - start) / straight
    e1 = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    r, theta, s = np.meshgrid(
        np.arange(1.0, radius + 0.5),
        np.linspace(0, 2 * np.pi, 24, endpoint=False),
        np.arange(-10.0, 10.5, 5.0),
        indexing="ij",
    )
    ways = worst + (r * np.cos(theta)).reshape(-1, 1) * e1 + (r * np.sin(theta)).reshape(-1, 1) * e2
    ways = ways + s.reshape(-1, 1) * axis
    lengths = np.linalg.norm(ways - start, axis=1) + np.linalg.norm(end - ways, axis=1)
    ways, lengths = ways[np.argsort(lengths, kind="stable")], np.sort(lengths, kind="stable")
    for way, length in zip(ways, lengths):
        if (
            segment_clearance(mesh, way, way, step, clearance) >= clearance
            and segment_clearance(mesh, start, way, step, clearance) >= clearance
            and segment_clearance(mesh, way, end, step, clearance) >= clearance
        ):
            return float(length)
    return float("inf")


def blocked_length(
    mesh: trimesh.Trimesh,
    start: np.ndarray,
    end: np.ndarray,
    clearance: float = 5.0,
    step: float = 0.5,
) -> float:
    """Length (mm) of the stretch of a straight segment closer than ``clearance`` to the mesh."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    count = max(2, int(np.ceil(np.linalg.norm(end - start) / step)) + 1)
    points = np.linspace(start, end, count)
    close = distance_to_mesh(mesh, points, clearance) < clearance
    return float(close.sum() * np.linalg.norm(end - start) / (count - 1))
