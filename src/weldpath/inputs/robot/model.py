"""A 6-axis robot arm read from a URDF: the serial chain base -> flange and its limits.

Lengths are in mm (the part frame's unit; the URDF's metres are converted on reading),
angles in radians, joint values in the URDF's order and sign. :meth:`RobotModel.fk` is the
forward kinematics straight from the URDF's joint origins and axes, vectorised over any
number of joint vectors; inverse kinematics is in :mod:`weldpath.robot.kinematics`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

N_AXES = 6


@dataclass(frozen=True, eq=False)
class RobotModel:
    """The kinematic chain of a 6-revolute-axis arm.

    Attributes
    ----------
    name
        The robot's name (the URDF's ``<robot name>``, or the built-in name).
    path
        The URDF file.
    base_link, flange
        The chain's first and last link; poses are of ``flange`` in ``base_link``'s frame.
    joint_names, links
        The six movable joints in chain order, and the link each one moves.
    origins
        (6, 4, 4): each joint's frame in its parent joint's frame at zero angle (fixed joints
        in between folded in; the first relative to ``base_link``), translations in mm.
    axes
        (6, 3): each joint's unit axis in its own frame.
    tip
        (4, 4): the flange in the last joint's frame, mm.
    lower, upper, velocity
        (6,): joint limits (rad) and axis speeds (rad/s) from the URDF's ``<limit>``.
    acceleration
        (6,) rad/s², from ``limits.toml`` beside the URDF, or ``None`` when there is none.
    jerk
        (6,) rad/s³, from ``limits.toml``'s optional ``[jerk]``, or ``None`` (no jerk limit).
    home
        (6,) rad: the robot's joint-space home from ``limits.toml``'s ``[home]`` (degrees),
        or ``None`` (then :func:`weldpath.robot.placement.home_configuration` derives one).
    """

    name: str
    path: Path
    base_link: str
    flange: str
    joint_names: tuple[str, ...]
    links: tuple[str, ...]
    origins: np.ndarray
    axes: np.ndarray
    tip: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray | None = None
    home: np.ndarray | None = None
    jerk: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("origins", "axes", "tip", "lower", "upper", "velocity"):
            a = np.array(getattr(self, name), dtype=np.float64)
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        for name in ("acceleration", "home", "jerk"):
            if getattr(self, name) is not None:
                a = np.array(getattr(self, name), dtype=np.float64)
                a.flags.writeable = False
                object.__setattr__(self, name, a)

    def joint_frames(self, q: np.ndarray) -> np.ndarray:
        """Frames (..., 7, 4, 4) of the six moved links and the flange in ``base_link``, for
        joint vectors ``q`` (..., 6): ``T_i = T_{i-1} origin_i R(axis_i, q_i)``, then the
        tip. Compiled (:func:`_chain_frames`): the arm's collision proofs ask it for a few
        joint vectors at a time, tens of thousands of times per plan, where NumPy's
        per-call overhead was most of the cost (117 us a call for 7 joint vectors, now 10 us)."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape[-1:] != (N_AXES,):
            raise ValueError(f"joint vectors must have 6 values, got shape {q.shape}")
        batch = q.shape[:-1]
        flat = np.ascontiguousarray(q.reshape(-1, N_AXES))
        out = _chain_frames(self.origins, self.axes, self.tip, flat)
        return out.reshape(*batch, N_AXES + 1, 4, 4)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """The flange pose(s) (..., 4, 4) in ``base_link`` (mm) for joint vectors (..., 6)."""
        return self.joint_frames(q)[..., N_AXES, :, :]

    def within_limits(self, q: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """(...,) True where every joint is inside its limits shrunk by ``margin`` rad."""
        q = np.asarray(q, dtype=np.float64)
        return np.all((q >= self.lower + margin) & (q <= self.upper - margin), axis=-1)

    def joint_points(self, q: np.ndarray) -> np.ndarray:
        """World points (..., 6, 3) on each joint axis (the joint frames' origins), mm."""
        return self.joint_frames(q)[..., :N_AXES, :3, 3]

    def joint_axes(self, q: np.ndarray) -> np.ndarray:
        """World unit axes (..., 6, 3) of the joints."""
        f = self.joint_frames(q)[..., :N_AXES, :3, :3]
        return np.einsum("...kij,kj->...ki", f, self.axes)


@njit(cache=True)
def _chain_frames(
    origins: np.ndarray, axes: np.ndarray, tip: np.ndarray, q: np.ndarray
) -> np.ndarray:  # pragma: no cover - compiled
    """(m, 7, 4, 4): :meth:`RobotModel.joint_frames` of the (m, 6) joint vectors ``q``; each
    joint's rotation by Rodrigues' formula ``I + sin(q) K + (1 - cos(q)) K^2`` (``K`` the unit
    axis' cross-product matrix), written out."""
    m = q.shape[0]
    out = np.empty((m, N_AXES + 1, 4, 4))
    t = np.empty((4, 4))
    u = np.empty((4, 4))
    r = np.empty((3, 3))
    for j in range(m):
        for a in range(4):
            for b in range(4):
                t[a, b] = 1.0 if a == b else 0.0
        for i in range(N_AXES):
            for a in range(4):  # u = t @ origins[i]
                for b in range(4):
                    u[a, b] = (
                        t[a, 0] * origins[i, 0, b]
                        + t[a, 1] * origins[i, 1, b]
                        + t[a, 2] * origins[i, 2, b]
                        + t[a, 3] * origins[i, 3, b]
                    )
            x, y, z = axes[i, 0], axes[i, 1], axes[i, 2]
            s, c = np.sin(q[j, i]), np.cos(q[j, i])
            v = 1.0 - c
            r[0, 0] = 1.0 + v * (-z * z - y * y)
            r[0, 1] = -s * z + v * (x * y)
            r[0, 2] = s * y + v * (x * z)
            r[1, 0] = s * z + v * (x * y)
            r[1, 1] = 1.0 + v * (-z * z - x * x)
            r[1, 2] = -s * x + v * (y * z)
            r[2, 0] = -s * y + v * (x * z)
            r[2, 1] = s * x + v * (y * z)
            r[2, 2] = 1.0 + v * (-y * y - x * x)
            for a in range(4):  # t = u @ [[r, 0], [0, 1]]
                for b in range(3):
                    t[a, b] = u[a, 0] * r[0, b] + u[a, 1] * r[1, b] + u[a, 2] * r[2, b]
                t[a, 3] = u[a, 3]
            out[j, i] = t
        for a in range(4):
            for b in range(4):
                out[j, N_AXES, a, b] = (
                    t[a, 0] * tip[0, b]
                    + t[a, 1] * tip[1, b]
                    + t[a, 2] * tip[2, b]
                    + t[a, 3] * tip[3, b]
                )
    return out
