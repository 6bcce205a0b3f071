"""The analogue of the paper's Figures 3 and 4: triangles with joints, and the grid model."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from weldpath.environment import Environment
from weldpath.environment.labelling import OBSTACLE
from weldpath.plotting.style import draw_joints, draw_mesh, frame_axes, new_figure, save

#: Draw at most this many obstacle cells (evenly subsampled) to keep files small and fast.
MAX_CELLS_DRAWN = 60_000


def save_grid_figure(
    env: Environment, path: str | os.PathLike[str], elev: float = 22, azim: float = -62
) -> None:
    """Two panels: the workpiece triangles with joints in red (Fig. 3), and the obstacle cells
    of the grid model with the joints and virtual joints (Fig. 4)."""
    fig, (ax1, ax2) = new_figure(2)
    assert env.workpiece is not None
    tri = env.workpiece.triangles
    pos = np.array([j.position for j in env.joints])
    ids = [j.id for j in env.joints]
    pts = np.concatenate([tri.reshape(-1, 3), pos])
    draw_mesh(ax1, tri, env.workpiece.mesh_index)
    draw_joints(ax1, pos, ids)
    frame_axes(
        ax1,
        pts,
        elev,
        azim,
        f"Workpiece: {env.workpiece.n_triangles} triangles, {len(ids)} joints (red)",
    )
    draw_cells(ax2, env)
    vpos = env.virtual_positions()
    draw_joints(ax2, pos, ids, labels=True)
    ax2.scatter(
        vpos[:, 0],
        vpos[:, 1],
        vpos[:, 2],
        s=14,
        marker="^",
        c="#111111",
        depthshade=False,
        label="virtual joints",
    )
    g = env.grid
    frame_axes(
        ax2,
        pts,
        elev,
        azim,
        f"Grid model: {g.obstacle_cells:,} obstacle cells of {g.cell:g} mm ({g.rule} rule)",
    )
    ax2.legend(loc="lower left", fontsize=8)
    save(fig, path)


def draw_cells(ax: Any, env: Environment) -> None:
    """Obstacle cell centres as small cubes-ish markers, shaded by height."""
    g = env.grid
    idx = np.argwhere(g.flags & OBSTACLE)
    if len(idx) > MAX_CELLS_DRAWN:
        idx = idx[:: int(np.ceil(len(idx) / MAX_CELLS_DRAWN))]
    c = g.index_to_world(idx)
    if len(c) == 0:
        return
    z0, z1 = float(c[:, 2].min()), float(c[:, 2].max())
    # shade by height, starting mid-blue so the lowest cells stay visible on white
    ax.scatter(
        c[:, 0],
        c[:, 1],
        c[:, 2],
        s=3.0,
        c=c[:, 2],
        cmap="Blues",
        marker="s",
        vmin=z0 - 0.7 * (z1 - z0 + 1e-9),
        vmax=z1,
        alpha=0.45,
        depthshade=False,
        linewidths=0,
    )
