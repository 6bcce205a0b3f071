"""Figure of docs/robot-programs.md: the paper scene's weld poses (tool axes at every weld).

Run from the repository root: ``python docs/figures/robot_poses.py`` -> docs/img/robot-poses.png
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import weldpath
from weldpath.robot.rotations import quaternion_to_matrix
from weldpath.scenes import get_scene

OUT = Path(__file__).resolve().parents[1] / "img" / "robot-poses.png"


def main() -> None:
    scene = get_scene("paper")
    plan = weldpath.plan(meshes=scene.meshes, joints=scene.joints, seed=0)
    tris = weldpath.load_workpiece(list(scene.meshes)).triangles
    fig = plt.figure(figsize=(8, 6.5))
    ax = fig.add_subplot(projection="3d")
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ax.add_collection3d(
        Poly3DCollection(tris, facecolor="0.85", edgecolor="0.6", linewidth=0.2, alpha=0.3)
    )
    path = plan.path_points()
    ax.plot(*path.T, color="0.3", lw=1.0, label="torch path (legs)")
    length = 20.0
    for jid in plan.sequence:
        pose = plan.pose(jid)
        r = quaternion_to_matrix(pose.quaternion)
        p = pose.position
        for axis, colour in zip(range(3), ("tab:red", "tab:green", "tab:blue")):
            ax.quiver(*p, *(r[:, axis] * length), color=colour, lw=1.4, arrow_length_ratio=0.25)
        ax.text(*(p + pose.normal * 6), str(jid), fontsize=7)
    ax.plot([], [], color="tab:red", label="tool x")
    ax.plot([], [], color="tab:green", label="tool y")
    ax.plot([], [], color="tab:blue", label="tool z (electrode, into the sheet)")
    pts = np.array([p.position for p in plan.poses])
    centre, half = pts.mean(axis=0), 0.6 * np.ptp(pts, axis=0).max()
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.view_init(elev=20, azim=-120)
    ax.set_title("Paper scene: tool frames at the 15 welds (continuity rule)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=130)


if __name__ == "__main__":
    main()
