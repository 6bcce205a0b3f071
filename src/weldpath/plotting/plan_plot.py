"""The analogue of the paper's Figure 10: the whole collision-free weld route over the part.

Two views of the same plan: the workpiece (part and clamps in their own colours), the torch
path coloured from the first leg (dark) to the last (light) so the direction reads at a glance,
every joint with its id and its place in the visiting order, the start (and home) marked.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d.art3d import Line3DCollection

from weldpath.inputs import Workpiece
from weldpath.model.plan import Plan
from weldpath.plotting.style import (
    JOINT_COLOR,
    MESH_FACES,
    draw_mesh,
    frame_axes,
    new_figure,
    save,
)

#: (elevation, azimuth) of the two panels: an oblique view and a view from above.
VIEWS = ((26.0, -62.0), (88.0, -90.0))
#: Frame the route and joints with this share of their extent as a margin (at least 25 mm);
#: triangles wholly outside the frame (a fixture's base plate, far clamps) are not drawn.
MARGIN = 0.12
PATH_CMAP = "plasma"
#: Above this many joints their labels drop the order number; above :data:`LABEL_MAX` only the
#: first and last joint of the route are labelled (and the markers shrink): 300 labels pile
#: into smudges over the route, and each costs the drawing time of hundreds of triangles.
#: plan.html shows every id on hover.
LABEL_ORDER_MAX = 60
LABEL_MAX = 120
#: Above this many visible triangles the mesh is drawn without edges: a car body's edges
#: grey it out into hatching and double the drawing time.
EDGES_MAX = 20_000
UNREACHABLE_COLOR = "#ff7f0e"  #: joints skipped as unreachable (as in the HTML view)


def save_plan_figure(
    plan: Plan,
    workpiece: Workpiece | None,
    path: str | os.PathLike[str],
    views: tuple[tuple[float, float], ...] = VIEWS,
    mesh_names: tuple[str, ...] = (),
) -> None:
    """Write the two-view figure of ``plan`` over ``workpiece`` (``None``: no mesh) to ``path``."""
    fig, axes = new_figure(len(views), width=7.0 * len(views), height=6.6)
    pts = plan.path_points()
    pos = np.array([j.position for j in plan.joints]).reshape(-1, 3)
    frame_pts = _frame(np.concatenate([pts, pos]))
    tri, index = _visible_triangles(workpiece, frame_pts)
    for k, (ax, (elev, azim)) in enumerate(zip(axes, views)):
        ax.computed_zorder = False  # route and joints always drawn over the (translucent) part
        if tri is not None:
            draw_mesh(ax, tri, index, alpha=0.32, edges=len(tri) <= EDGES_MAX)
        draw_route(ax, plan)
        title = "View A" if k == 0 else "View B (from above)"
        frame_axes(ax, frame_pts, elev, azim, title)
        if elev > 80:  # looking straight down: z ticks would pile up in a corner
            ax.set_zticks([])
            ax.set_zlabel("")
    gap = f", gap {100 * plan.gap:.2f} %" if plan.gap is not None else ""
    bound = (
        "optimal"
        if plan.optimal
        else (f"lower bound {plan.lower_bound:.2f} mm" if plan.lower_bound is not None else "")
    )
    seq = "-".join(plan.sequence)
    if len(seq) > 110:
        seq = seq[:107] + "..."
    fig.suptitle(
        f"Collision-free weld route: {plan.total_length:.2f} mm ({bound}{gap})\n"
        f"{'home-' if plan.home is not None else ''}{seq}"
        f"{'-home' if plan.home is not None else ''}",
        fontsize=10,
    )
    handles = [
        Line2D(
            [],
            [],
            color=colormaps[PATH_CMAP](0.1),
            lw=2,
            label="torch path (dark: first leg, light: last)",
        ),
        Line2D([], [], color=JOINT_COLOR, marker="o", lw=0, label=_joint_legend(len(plan.joints))),
        Line2D([], [], color="#2ca02c", marker="*", ms=11, lw=0, label="start"),
    ]
    if plan.home is not None:
        handles.append(Line2D([], [], color="black", marker="s", lw=0, label="home"))
    if plan.unreachable:
        handles.append(
            Line2D(
                [],
                [],
                color=UNREACHABLE_COLOR,
                marker="x",
                lw=0,
                label=f"unreachable, not welded ({len(plan.unreachable)})",
            )
        )
    if workpiece is not None:
        names = mesh_names or tuple(
            os.path.splitext(os.path.basename(str(s.path)))[0] for s in workpiece.sources
        )
        for i, name in enumerate(names[: len(MESH_FACES)]):
            handles.append(
                Line2D(
                    [],
                    [],
                    color=MESH_FACES[i % len(MESH_FACES)],
                    marker="s",
                    ms=9,
                    lw=0,
                    label=name,
                )
            )
    fig.legend(
        handles=handles, loc="lower center", ncol=min(len(handles), 6), fontsize=8, frameon=False
    )
    fig.tight_layout(rect=(0, 0.05, 1, 0.93))
    save(fig, path)


def _joint_legend(n: int) -> str:
    if n <= LABEL_ORDER_MAX:
        return "weld joint: id #order"
    if n <= LABEL_MAX:
        return "weld joint: id"
    return "weld joint (first and last labelled; every id in plan.html)"


def _frame(points: np.ndarray) -> np.ndarray:
    """(2, 3) corners of the box around ``points`` grown by the margin."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    grow = max(MARGIN * float((hi - lo).max()), 25.0)
    return np.stack([lo - grow, hi + grow])


def _visible_triangles(
    workpiece: Workpiece | None, frame: np.ndarray
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The triangles with a vertex inside the cube ``frame_axes`` will show."""
    if workpiece is None:
        return None, None
    centre = frame.mean(axis=0)
    half = float((frame[1] - frame[0]).max()) / 2 * 1.05
    tri = workpiece.triangles
    inside = (np.abs(tri - centre) <= half).all(axis=2).any(axis=1)
    return tri[inside], workpiece.mesh_index[inside]


def draw_route(ax: Any, plan: Plan, labels: bool = True) -> None:
    """Legs coloured by their place in the route, joints with ``id #order`` labels."""
    cmap = colormaps[PATH_CMAP]
    n = max(len(plan.legs), 1)
    # one collection of polylines, not a line per leg (a 3D line autoscales the axes as it is
    # added: 290 legs took 1.2 s); the axes' limits are set by frame_axes
    lines = [np.asarray(leg.waypoints, dtype=np.float64).reshape(-1, 3) for leg in plan.legs]
    colors = [cmap(0.85 * k / n) for k in range(len(lines))]
    ax.add_collection3d(Line3DCollection(lines, colors=colors, linewidths=1.9, zorder=5))
    order = {jid: k + 1 for k, jid in enumerate(plan.sequence)}
    skipped = {u.id for u in plan.unreachable}
    welded = [j for j in plan.joints if j.id not in skipped and j.virtual is not None]
    pos = np.array([j.position for j in welded]).reshape(-1, 3)
    many = len(plan.joints) > LABEL_MAX
    ax.scatter(
        pos[:, 0],
        pos[:, 1],
        pos[:, 2],
        s=9 if many else 22,
        c=JOINT_COLOR,
        depthshade=False,
        zorder=10,
    )
    lost = np.array([j.position for j in plan.joints if j.id in skipped]).reshape(-1, 3)
    if len(lost):  # joints skipped as unreachable: not welded
        ax.scatter(
            lost[:, 0],
            lost[:, 1],
            lost[:, 2],
            s=40,
            marker="x",
            c=UNREACHABLE_COLOR,
            depthshade=False,
            zorder=10,
        )
    if labels:
        big = len(plan.joints) > LABEL_ORDER_MAX
        if many:  # only the route's ends
            ends = {plan.sequence[0], plan.sequence[-1]} if plan.sequence else set()
            welded = [j for j in welded if j.id in ends]
        for j in welded:
            text = f" {j.id}" if big else f" {j.id} #{order.get(j.id, '?')}"
            at = j.virtual + 0.6 * (j.virtual - j.position)  # off the metal, torch side
            ax.text(*at, text, color="#7a0000", fontsize=6 if big else 7.5, zorder=11)
    first = plan.joint(plan.sequence[0]).virtual if plan.sequence else None
    if first is not None:
        ax.scatter(*first, s=150, marker="*", c="#2ca02c", depthshade=False, zorder=12)
    if plan.home is not None:
        ax.scatter(*plan.home, s=60, marker="s", c="black", depthshade=False, zorder=12)
