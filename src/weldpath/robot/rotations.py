"""Rotation matrices, quaternions and the robot makers' Euler angles.

Conventions (also in docs/robot-programs.md):

* a rotation matrix ``R`` has the tool axes as columns: ``R = [x y z]`` in the part frame;
* quaternions are (w, x, y, z), unit, with w >= 0 (ABB's q1..q4 = w, x, y, z);
* KUKA A, B, C: intrinsic Z-Y'-X'' Euler angles, ``R = Rz(A) @ Ry(B) @ Rx(C)``;
* FANUC W, P, R: fixed-axis X-Y-Z rotations, ``R = Rz(R) @ Ry(P) @ Rx(W)``; the same matrix,
  so (W, P, R) = (C, B, A).

All angles in degrees at the interface.
"""

from __future__ import annotations

import math

import numpy as np

#: |cos B| below this is treated as gimbal lock in :func:`matrix_to_zyx` (C is set to 0).
_GIMBAL = 1e-9


def rot_x(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def zyx_to_matrix(a: float, b: float, c: float) -> np.ndarray:
    """``Rz(a) @ Ry(b) @ Rx(c)`` (KUKA A, B, C; FANUC R, P, W)."""
    return rot_z(a) @ rot_y(b) @ rot_x(c)


def matrix_to_zyx(r: np.ndarray) -> tuple[float, float, float]:
    """(A, B, C) degrees with ``r = Rz(A) Ry(B) Rx(C)``, B in [-90, 90]; C = 0 at gimbal lock."""
    r = np.asarray(r, dtype=np.float64)
    sb = -float(np.clip(r[2, 0], -1.0, 1.0))
    cb = math.hypot(r[0, 0], r[1, 0])
    b = math.atan2(sb, cb)
    if cb > _GIMBAL:
        a = math.atan2(r[1, 0], r[0, 0])
        c = math.atan2(r[2, 1], r[2, 2])
    else:  # B = +-90: only A - C (or A + C) is defined
        a = math.atan2(-r[0, 1], r[1, 1])
        c = 0.0
    return _deg(a), _deg(b), _deg(c)


def matrix_to_wpr(r: np.ndarray) -> tuple[float, float, float]:
    """FANUC (W, P, R) degrees: ``r = Rz(R) Ry(P) Rx(W)``."""
    a, b, c = matrix_to_zyx(r)
    return c, b, a


def matrix_to_quaternion(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's branch choice)."""
    m = np.asarray(r, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    diag = (tr, m[0, 0], m[1, 1], m[2, 2])
    k = int(np.argmax(diag))
    if k == 0:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(max(1.0 + m[0, 0] - m[1, 1] - m[2, 2], 0.0))
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(max(1.0 - m[0, 0] + m[1, 1] - m[2, 2], 0.0))
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(max(1.0 - m[0, 0] - m[1, 1] + m[2, 2], 0.0))
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    out = np.array(q, dtype=np.float64)
    out /= np.linalg.norm(out)
    return -out if out[0] < 0 else out


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (w, x, y, z) (normalised first)."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def slerp(q0: np.ndarray, q1: np.ndarray, t: float) -> np.ndarray:
    """Spherical interpolation between unit quaternions, the short way round; w >= 0."""
    a, b = np.asarray(q0, dtype=np.float64), np.asarray(q1, dtype=np.float64)
    dot = float(a @ b)
    if dot < 0:
        b, dot = -b, -dot
    if dot > 1 - 1e-12:
        q = a + t * (b - a)
    else:
        theta = math.acos(min(dot, 1.0))
        q = (math.sin((1 - t) * theta) * a + math.sin(t * theta) * b) / math.sin(theta)
    q = q / np.linalg.norm(q)
    return -q if q[0] < 0 else q


def _deg(rad: float) -> float:
    d = math.degrees(rad)
    return 0.0 if abs(d) < 1e-12 else d
