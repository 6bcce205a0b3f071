"""Pictures of the built-in scenes for the docs (``python -m tools.scenegen --pictures DIR``).

Like the rest of :mod:`weldpath.plotting`, figures are made without pyplot (no backend chosen).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import (
    Line3DCollection,
    Poly3DCollection,
)

from weldpath.outputs.atomic import atomic_path
from weldpath.scenes.biw import build_biw, sample_welds

#: (elevation, azimuth) of the two views: from the torch side, and from above/behind.
VIEWS: tuple[tuple[float, float], ...] = ((20.0, -125.0), (28.0, -155.0))


def _feature_edges(mesh: trimesh.Trimesh, angle: float = 0.35) -> np.ndarray:
    """Segments (k, 2, 3) of boundary edges and creases sharper than ``angle`` radians."""
    sharp = mesh.face_adjacency_edges[mesh.face_adjacency_angles > angle]
    edges = mesh.edges_sorted
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    boundary = unique[counts == 1]
    return mesh.vertices[np.concatenate([sharp, boundary])]


def render_scene(
    path: Path,
    meshes: Sequence[tuple[trimesh.Trimesh, str]],
    joints: dict[str, np.ndarray],
    title: str,
) -> Path:
    """Draw ``meshes`` (mesh, colour) and red labelled ``joints`` in two views into a PNG."""
    light = np.array([-0.4, -0.8, 0.6]) / np.linalg.norm([-0.4, -0.8, 0.6])
    fig = Figure(figsize=(12, 5.8), dpi=90)
    everything = np.concatenate([m.vertices for m, _ in meshes])
    lo, hi = everything.min(0), everything.max(0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2
    points = np.array(list(joints.values()))
    for k, (elev, azim) in enumerate(VIEWS):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.computed_zorder = False  # joints and labels always on top of the sheets
        triangles, colours, edges = [], [], []
        for mesh, colour in meshes:
            edges.append(_feature_edges(mesh))
            # small faces make matplotlib's painter's-algorithm depth sort much more reliable
            vertices, faces = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, 12.0)
            mesh = trimesh.Trimesh(vertices, faces, process=False)
            triangles.append(mesh.triangles)
            colours.append(_shaded(mesh, colour, light, 0.55, 0.45))
        _add_faces(ax, triangles, colours)
        ax.add_collection3d(
            Line3DCollection(np.concatenate(edges), colors=(0, 0, 0, 0.45), linewidths=0.5)
        )
        ax.scatter(*points.T, color="red", edgecolors="darkred", s=26, depthshade=False, zorder=10)
        for name, p in joints.items():
            ax.text(
                *(p + np.array([0, 0, 7])),
                name,
                color="darkred",
                fontsize=9,
                fontweight="bold",
                zorder=11,
            )
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        ax.set_title(f"view {'AB'[k]}: elev {elev:g}, azim {azim:g}", fontsize=9)
    fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
    return Path(path)


def render_biw(path: Path, welds: int = 300, seed: int = 0) -> Path:
    """Draw the ``biw`` body with its spot welds: the whole body, and a cut-away view without
    the left body side and the roof that shows the box sections, the cabin and the welds."""
    model = build_biw()
    points = sample_welds(welds, seed)
    light = np.array([-0.3, -0.6, 0.75]) / np.linalg.norm([-0.3, -0.6, 0.75])
    colours = {"sections": "#7f95ad", "sheets": "#c9ced4", "panels": "#e3d6b8", "roof": "#c7a26b"}
    fig = Figure(figsize=(15, 6.2), dpi=90)
    everything = np.concatenate([p.mesh.vertices for p in model.body])
    lo, hi = everything.min(0), everything.max(0)
    views = (
        ("whole body", (24.0, -58.0), False),
        ("cut away: left side and roof removed", (30.0, -62.0), True),
    )
    for k, (label, (elev, azim), cut) in enumerate(views):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.computed_zorder = False
        triangles, shades = [], []
        parts = [(p, "sections" if p.shell is not None else "sheets") for p in model.body]
        parts += [(p, "roof" if p.name == "roof" else "panels") for p in model.panels]
        for part, kind in parts:
            if cut and (part.name in ("roof", "body_side_l")):
                continue
            mesh = part.mesh
            vertices, faces = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, 30.0)
            if part.name.startswith("body_side"):
                # drawn 40 mm outboard: matplotlib sorts faces by depth (painter's algorithm),
                # which cannot order the skin and the sections 10 mm behind it reliably
                vertices = vertices + np.array([0.0, 40.0 * np.sign(vertices[0, 1]), 0.0])
            mesh = trimesh.Trimesh(vertices, faces, process=False)
            triangles.append(mesh.triangles)
            shades.append(_shaded(mesh, colours[kind], light, 0.5, 0.5))
        _add_faces(ax, triangles, shades)
        if cut:
            reach = points.positions[~points.sealed]
            ax.scatter(
                *reach.T,
                color="red",
                s=7,
                depthshade=False,
                zorder=10,
                label=f"{len(reach)} reachable welds",
            )
            sealed = points.positions[points.sealed]
            ax.scatter(
                *sealed.T,
                color="black",
                marker="x",
                s=22,
                depthshade=False,
                zorder=11,
                label=f"{len(sealed)} welds inside the closed sills",
            )
            ax.legend(loc="upper left", fontsize=8)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(tuple(hi - lo), zoom=1.25)
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_zlabel("z (mm)")
        ax.set_title(label, fontsize=10)
    count = sum(len(p.mesh.faces) for p in (*model.body, *model.panels))
    fig.suptitle(f"weldpath scene 'biw': {count:,} triangles, {welds} spot welds (seed {seed})")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
    return Path(path)


def _shaded(
    mesh: trimesh.Trimesh, colour: str, light: np.ndarray, ambient: float, diffuse: float
) -> np.ndarray:
    """(m, 3) face colours: ``colour`` lit by the unit vector ``light`` on both sides."""
    shade = ambient + diffuse * np.abs(mesh.face_normals @ light)
    return np.clip(shade[:, None] * np.array(to_rgb(colour)), 0, 1)


def _add_faces(ax: Any, triangles: list[np.ndarray], colours: list[np.ndarray]) -> None:
    """Every mesh's faces as one collection, so that they are depth-sorted together."""
    ax.add_collection3d(
        Poly3DCollection(
            np.concatenate(triangles),
            facecolors=np.concatenate(colours),
            edgecolors="none",
            linewidths=0.0,
        )
    )
