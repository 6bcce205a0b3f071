"""The analogue of the paper's Figures 6 and 9: local paths between two joints over the part.

Two views (A oblique, B from above) of the workpiece near the query, the start and goal joints
and one or more local paths, e.g. the ACO grid route (Figure 6) and its secondary optimisation
(Figure 9) in one picture.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

from weldpath.inputs import Workpiece
from weldpath.plotting.convergence import SERIES_COLORS
from weldpath.plotting.style import draw_joints, draw_mesh, frame_axes, new_figure, save

#: (elevation, azimuth) of views A and B.
VIEWS = ((24.0, -58.0), (88.0, -90.0))


def plot_local_paths(
    workpiece: Workpiece | None,
    paths: Mapping[str, np.ndarray],
    joints: Mapping[str, np.ndarray],
    path: str | os.PathLike[str],
    title: str = "",
    margin: float = 40.0,
) -> None:
    """Draw ``paths`` (label -> (k, 3) mm) and ``joints`` (id -> (3,) mm) over the triangles of
    ``workpiece`` within ``margin`` mm of them, in views A and B, and save to ``path``."""
    pts = np.concatenate(
        [np.asarray(p, dtype=np.float64).reshape(-1, 3) for p in paths.values()]
        + [np.asarray(list(joints.values()), dtype=np.float64).reshape(-1, 3)]
    )
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    fig, axes = new_figure(2, width=13.0, height=6.2)
    tri = index = None
    if workpiece is not None:
        near = ((workpiece.triangles >= lo) & (workpiece.triangles <= hi)).all(axis=2).any(axis=1)
        tri, index = workpiece.triangles[near], workpiece.mesh_index[near]
    for ax, (elev, azim), name in zip(axes, VIEWS, ("View A", "View B (from above)")):
        ax.computed_zorder = False  # paths and joints over the translucent part
        if tri is not None and len(tri):
            draw_mesh(ax, tri, index, alpha=0.3)
        for n, (label, wp) in enumerate(paths.items()):
            wp = np.asarray(wp, dtype=np.float64).reshape(-1, 3)
            ax.plot(
                wp[:, 0],
                wp[:, 1],
                wp[:, 2],
                color=SERIES_COLORS[n % len(SERIES_COLORS)],
                lw=1.8,
                label=label,
                zorder=5,
            )
        draw_joints(ax, np.asarray(list(joints.values())).reshape(-1, 3), list(joints))
        frame_axes(ax, np.stack([lo, hi]), elev, azim, name)
        if elev > 80:  # looking straight down: z ticks would pile up in a corner
            ax.set_zticks([])
            ax.set_zlabel("")
    axes[0].legend(fontsize=8, loc="upper left")
    if title:
        fig.suptitle(title, fontsize=10)
    save(fig, path)
