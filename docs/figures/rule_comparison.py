"""Make docs/img/rule-comparison.png: why weldpath's default obstacle rule is 'distance'.

A sheet-metal flange: a 60 mm wall bent at a right angle, its free edge at the top. The slice
through the grid shows cells that the paper's rule (projection inside a triangle) leaves free
although they are closer than the clearance to the metal: round the bend and past the edge.

Run: ``python docs/figures/rule_comparison.py``
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from weldpath.environment import ClearanceChecker, GridParams, build_grid
from weldpath.environment.labelling import OBSTACLE

OUT = Path(__file__).resolve().parent.parent / "img" / "rule-comparison.png"


def flange() -> np.ndarray:
    """Two rectangles (4 triangles) in y in [-40, 40]: floor z=0 for x in [0, 60], wall x=0 for
    z in [0, 60]; their shared edge is the bend, the wall's top edge is a free sheet edge."""
    y0, y1 = -40.0, 40.0
    floor = [[[0, y0, 0], [60, y0, 0], [60, y1, 0]], [[0, y0, 0], [60, y1, 0], [0, y1, 0]]]
    wall = [[[0, y0, 0], [0, y1, 0], [0, y1, 60]], [[0, y0, 0], [0, y1, 60], [0, y0, 60]]]
    return np.array(floor + wall, dtype=float)


def main() -> None:
    tri = flange()
    bounds = np.array([[-20.0, -40, -20], [80, 40, 80]])
    grids = {
        r: build_grid(tri, bounds, GridParams(cell=2.5, clearance=5.0, rule=r))
        for r in ("paper", "distance")
    }
    checker = ClearanceChecker.build(tri, 10.0)
    g_d, g_p = grids["distance"], grids["paper"]
    j = g_d.world_to_index(np.array([0.0, 0.0, 0.0]))[1]
    obs_d = (g_d.flags[:, j, :] & OBSTACLE) != 0
    obs_p = (g_p.flags[:, j, :] & OBSTACLE) != 0
    cls = np.zeros(obs_d.shape, dtype=int)
    cls[obs_p] = 1
    cls[obs_d & ~obs_p] = 2
    idx = np.argwhere(cls == 2)
    pts = g_d.index_to_world(np.column_stack([idx[:, 0], np.full(len(idx), j), idx[:, 1]]))
    dmin = checker.point_distance(pts).min() if len(pts) else float("nan")
    x = g_d.origin[0] + np.arange(g_d.shape[0]) * g_d.cell
    z = g_d.origin[2] + np.arange(g_d.shape[2]) * g_d.cell
    fig, ax = plt.subplots(figsize=(7.2, 6.2), dpi=120)
    cmap = ListedColormap(["#f7f7f7", "#4a78b5", "#e4572e"])
    ax.pcolormesh(
        x,
        z,
        cls.T,
        cmap=cmap,
        vmin=0,
        vmax=2,
        shading="nearest",
        edgecolors="#dddddd",
        linewidth=0.2,
    )
    ax.plot([0, 60], [0, 0], color="k", lw=3)
    ax.plot([0, 0], [0, 60], color="k", lw=3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    n_leak = int((cls == 2).sum())
    ax.set_title(
        "Slice through a bent flange, clearance 5 mm (cells shown at 2.5 mm)\n"
        f"blue: obstacle by both rules; red: {n_leak} cells the paper's rule leaves free\n"
        f"though as close as {dmin:.2f} mm to the metal",
        fontsize=9,
    )
    from matplotlib.patches import Patch

    ax.legend(
        handles=[
            Patch(color="#4a78b5", label="obstacle (paper and distance rule)"),
            Patch(color="#e4572e", label="obstacle only by the distance rule"),
            Patch(color="#f7f7f7", label="free"),
        ],
        loc="upper right",
        fontsize=8,
    )
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT)
    print(f"wrote {OUT}: {n_leak} leak cells in the slice, closest {dmin:.2f} mm")


if __name__ == "__main__":
    main()
