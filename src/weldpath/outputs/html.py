"""Interactive 3D view of a plan that works offline (plotly, JavaScript embedded in the file).

Part and clamps as shaded meshes (one trace each, toggled from the legend), the torch path as a
line coloured along the route, joints with their ids and visiting order on hover, virtual
joints, start and home, and the joints skipped as unreachable (orange crosses, with the reason).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from weldpath.inputs import Workpiece
from weldpath.outputs.atomic import atomic_path
from weldpath.plan_data import Plan

MESH_COLOURS = ("#b9c0c8", "#e0a458", "#8fbf8f", "#c49bd6", "#9fc5e8", "#f4cccc")
UNREACHABLE_COLOUR = "#ff7f0e"  #: joints skipped as unreachable


def torch_side_eye(positions: np.ndarray, virtual: np.ndarray) -> dict[str, float]:
    """Camera position looking at the part from the side the torch works from (the mean
    joint-to-virtual-joint direction), raised a little, so the path is not hidden behind it."""
    d = (virtual - positions).mean(axis=0) if len(positions) else np.zeros(3)
    n = float(np.linalg.norm(d[:2]))
    if n < 1e-9:
        return {"x": -1.25, "y": -1.25, "z": 1.1}
    # horizontal part of the torch side, turned 30 degrees for depth, and lifted
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    hx, hy = d[0] / n, d[1] / n
    hx, hy = c * hx - s * hy, s * hx + c * hy
    return {"x": 1.7 * hx, "y": 1.7 * hy, "z": 0.9}


def write_plan_html(plan: Plan, workpiece: Workpiece | None, path: str | os.PathLike[str],
                    title: str = "weldpath plan") -> Path:
    """Write a self-contained HTML page (about 4 MB with plotly.js) showing ``plan``."""
    import plotly.graph_objects as go

    traces = []
    if workpiece is not None:
        for k, src in enumerate(workpiece.sources):
            tri = workpiece.triangles[workpiece.mesh_index == k].reshape(-1, 3)
            verts, inverse = np.unique(np.round(tri, 6), axis=0, return_inverse=True)
            faces = inverse.reshape(-1, 3)
            traces.append(go.Mesh3d(
                x=verts[:, 0], y=verts[:, 1], z=verts[:, 2],
                i=faces[:, 0], j=faces[:, 1], k=faces[:, 2],
                color=MESH_COLOURS[k % len(MESH_COLOURS)], opacity=0.55, flatshading=True,
                name=Path(str(src.path)).stem, showlegend=True, hoverinfo="name"))
    pts = plan.path_points()
    if len(pts):
        along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        traces.append(go.Scatter3d(
            x=pts[:, 0], y=pts[:, 1], z=pts[:, 2], mode="lines", name="torch path",
            line={"width": 6, "color": along, "colorscale": "Plasma"},
            hovertemplate="%{x:.1f}, %{y:.1f}, %{z:.1f} mm<extra>path</extra>"))
    order = {jid: k + 1 for k, jid in enumerate(plan.sequence)}
    reasons = {u.id: u.reason for u in plan.unreachable}
    welded = [j for j in plan.joints if j.id not in reasons and j.virtual is not None]
    pos = np.array([j.position for j in welded]).reshape(-1, 3)
    virt = np.array([j.virtual for j in welded]).reshape(-1, 3)
    labels = [f"{j.id} (#{order.get(j.id, '?')})" for j in welded]
    traces.append(go.Scatter3d(
        x=pos[:, 0], y=pos[:, 1], z=pos[:, 2], mode="markers+text", name="weld joints",
        text=labels, textposition="top center", textfont={"size": 11, "color": "#7a0000"},
        marker={"size": 4, "color": "#d62728"}, hovertext=labels, hoverinfo="text"))
    traces.append(go.Scatter3d(
        x=virt[:, 0], y=virt[:, 1], z=virt[:, 2], mode="markers", name="virtual joints",
        marker={"size": 2.5, "color": "#111111", "symbol": "diamond"}, visible="legendonly"))
    skipped = [j for j in plan.joints if j.id in reasons]
    if skipped:
        up = np.array([j.position for j in skipped]).reshape(-1, 3)
        text = [f"{j.id}: unreachable, {reasons[j.id]}" for j in skipped]
        traces.append(go.Scatter3d(
            x=up[:, 0], y=up[:, 1], z=up[:, 2], mode="markers+text",
            name=f"unreachable joints ({len(skipped)}, not welded)",
            text=[j.id for j in skipped], textposition="top center",
            textfont={"size": 11, "color": UNREACHABLE_COLOUR},
            marker={"size": 6, "color": UNREACHABLE_COLOUR, "symbol": "x"},
            hovertext=text, hoverinfo="text"))
    if plan.sequence and plan.joint(plan.sequence[0]).virtual is not None:
        s = plan.joint(plan.sequence[0]).virtual
        traces.append(go.Scatter3d(x=[s[0]], y=[s[1]], z=[s[2]], mode="markers", name="start",
                                   marker={"size": 8, "color": "#2ca02c", "symbol": "diamond"}))
    if plan.home is not None:
        h = plan.home
        traces.append(go.Scatter3d(x=[h[0]], y=[h[1]], z=[h[2]], mode="markers", name="home",
                                   marker={"size": 7, "color": "black", "symbol": "square"}))
    bound = "optimal" if plan.optimal else (f"gap {100 * plan.gap:.2f} % to the lower bound"
                                             if plan.gap is not None else "")
    skip = ""
    if plan.unreachable:
        ids = ", ".join(u.id for u in plan.unreachable[:10])
        more = f" and {len(plan.unreachable) - 10} more" if len(plan.unreachable) > 10 else ""
        skip = f"; {len(plan.unreachable)} unreachable joints not welded: {ids}{more}"
    fig = go.Figure(traces)
    fig.update_layout(
        title=f"{title}: {plan.total_length:.2f} mm, {len(plan.sequence)} joints ({bound}){skip}",
        scene={"aspectmode": "data", "xaxis_title": "X (mm)", "yaxis_title": "Y (mm)",
               "zaxis_title": "Z (mm)", "camera": {"eye": torch_side_eye(pos, virt)}},
        legend={"itemsizing": "constant"}, margin={"l": 0, "r": 0, "t": 40, "b": 0})
    with atomic_path(path) as tmp:
        fig.write_html(str(tmp), include_plotlyjs=True, full_html=True)
    return Path(path)
