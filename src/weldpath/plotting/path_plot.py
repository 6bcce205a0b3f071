"""One local path over the part: the analogue of the paper's Figures 6 and 9 for ``weldpath
path --png``. Two views (A oblique, B from above) of the workpiece near the query, the two
joints in red and the path (with the raw search path behind it when given)."""

from __future__ import annotations

import os

import numpy as np

from weldpath.environment import Environment
from weldpath.local.base import PathResult
from weldpath.plotting.aco_paths import plot_local_paths


def save_path_figure(
    env: Environment,
    result: PathResult,
    from_id: str,
    to_id: str,
    path: str | os.PathLike[str],
    raw: np.ndarray | None = None,
) -> None:
    """Write the two-view figure of ``result`` from joint ``from_id`` to ``to_id`` to ``path``;
    ``raw`` (k, 3) is an optional second polyline (e.g. the path before shortcutting)."""
    paths: dict[str, np.ndarray] = {}
    if raw is not None and len(raw):
        paths["before shortcut"] = np.asarray(raw, dtype=np.float64)
    paths[f"{result.planner}: {result.length:.2f} mm"] = result.waypoints
    joints = {jid: env.joints[env.joint_index(jid)].position for jid in (from_id, to_id)}
    title = (
        f"{from_id} -> {to_id} with {result.planner}: {result.length:.2f} mm, "
        f"{len(result.waypoints)} waypoints, {1e3 * result.time_s:.1f} ms"
    )
    plot_local_paths(env.workpiece, paths, joints, path, title=title)
