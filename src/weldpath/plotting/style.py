"""Shared figure helpers: 3D axes framing, mesh drawing, atomic saving.

Figures are :class:`matplotlib.figure.Figure` objects made without pyplot, so weldpath never
selects a backend (a user's interactive backend stays as it is) and needs no display.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from weldpath.outputs.atomic import atomic_path

JOINT_COLOR = "#d62728"
PATH_COLOR = "#1f4fd1"
MESH_FACE = "#b9c0c8"
MESH_EDGE = "#59636e"
#: Colours for up to six meshes (part, clamps, ...).
MESH_FACES = ("#b9c0c8", "#e0a458", "#8fbf8f", "#c49bd6", "#9fc5e8", "#f4cccc")


def new_figure(n_axes: int = 2, width: float = 13.0, height: float = 6.0) -> tuple[Any, list]:
    fig = Figure(figsize=(width, height), dpi=110)
    axes = [fig.add_subplot(1, n_axes, i + 1, projection="3d") for i in range(n_axes)]
    return fig, axes


def draw_mesh(
    ax: Any,
    triangles: np.ndarray,
    mesh_index: np.ndarray | None = None,
    alpha: float = 0.55,
    edges: bool = True,
) -> None:
    """Draw (m, 3, 3) triangles, coloured per source mesh."""
    if mesh_index is None:
        mesh_index = np.zeros(len(triangles), dtype=int)
    for k in np.unique(mesh_index):
        sel = triangles[mesh_index == k]
        coll = Poly3DCollection(
            sel,
            facecolor=MESH_FACES[int(k) % len(MESH_FACES)],
            edgecolor=MESH_EDGE if edges else "none",
            linewidths=0.15,
            alpha=alpha,
        )
        ax.add_collection3d(coll)


def draw_joints(
    ax: Any,
    positions: np.ndarray,
    ids: list[str] | tuple[str, ...],
    labels: bool = True,
    size: float = 28,
    color: str = JOINT_COLOR,
) -> None:
    ax.scatter(
        positions[:, 0],
        positions[:, 1],
        positions[:, 2],
        s=size,
        c=color,
        depthshade=False,
        zorder=10,
    )
    if labels:
        for p, jid in zip(positions, ids):
            ax.text(p[0], p[1], p[2], f" {jid}", color="#7a0000", fontsize=8, zorder=11)


def frame_axes(ax: Any, points: np.ndarray, elev: float, azim: float, title: str = "") -> None:
    """Equal-aspect box around ``points`` (n, 3), a view direction and mm labels."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1.0) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("X (mm)", fontsize=8)
    ax.set_ylabel("Y (mm)", fontsize=8)
    ax.set_zlabel("Z (mm)", fontsize=8)
    ax.tick_params(labelsize=7)
    if title:
        ax.set_title(title, fontsize=10)


def save(fig: Any, path: str | os.PathLike[str]) -> None:
    """Save atomically (the figure is not registered with pyplot: nothing to close)."""
    fig.tight_layout()
    # the layout is done: with its engine left set, savefig would draw the whole figure once
    # more before drawing it (every mesh triangle projected and made a path again)
    fig.set_layout_engine(None)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=str(path).rsplit(".", 1)[-1].lower() or "png")
