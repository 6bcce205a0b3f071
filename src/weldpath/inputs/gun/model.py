"""The gun model: a triangle mesh in mm split into named parts, with its tool frame (TCP).

Conventions (docs/gun.md):

* the TCP is the fixed electrode's tip; its frame's z axis is the electrode axis, pointing
  from the fixed electrode into the sheet (the weld poses' tool z axis);
* the gun is modelled open: the moving electrode's tip lies ``opening`` mm along the axis from
  the TCP; closing moves the ``moving`` parts by ``-opening`` along the axis (exact for a
  C-gun, an approximation of the jaw's swing for an X-gun);
* ``tip`` parts (the electrode caps) are the only ones that may touch the sheet, inside the
  exempt zone round the weld point (:mod:`weldpath.environment.rules`).

The gun placed at a TCP pose ``T`` (part frame, 4x4) is ``T @ inverse(tcp)`` applied to the mesh.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Gun", "GunPart", "matrix_of_quaternion", "quaternion_of_matrix"]


def quaternion_of_matrix(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a 3x3 rotation (the robot programs' order)."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(np.asarray(rotation, dtype=np.float64)).as_quat()
    q = np.array([w, x, y, z])
    return -q if q[0] < 0 else q


def matrix_of_quaternion(q: np.ndarray) -> np.ndarray:
    """3x3 rotation of a quaternion (w, x, y, z), normalised first: scipy's closed form,
    term for term (the same bits; a path check converts a pose per sample, and a
    ``Rotation`` costs 60 us to make)."""
    w, x, y, z = (float(v) for v in np.asarray(q, dtype=np.float64))
    n = math.sqrt(x * x + y * y + z * z + w * w)
    w, x, y, z = w / n, x / n, y / n, z / n
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array(
        [
            [x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
            [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
            [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2],
        ]
    )


@dataclass(frozen=True)
class GunPart:
    """A named run of the gun's triangles ``[start, stop)``; ``moving``: opens with the
    jaw; ``tip``: an electrode cap that may touch the sheet at the weld."""

    name: str
    start: int
    stop: int
    moving: bool = False
    tip: bool = False

    @property
    def n_triangles(self) -> int:
        return self.stop - self.start


@dataclass(frozen=True, eq=False)
class Gun:
    """A spot-welding gun: triangles (mm, mesh coordinates), parts, TCP frame and opening.

    Attributes
    ----------
    name
        ``"c-gun"``, ``"x-gun"`` or the user's name from ``gun.toml``.
    triangles
        (m, 3, 3) float64 vertex coordinates in the mesh's frame, mm.
    parts
        Named runs of the triangles, in order, covering all of them.
    tcp
        4x4 pose of the TCP frame in mesh coordinates (rotation columns x, y, z = axis).
    opening
        Jaw opening (stroke), mm: the moving tip is at ``tcp @ (0, 0, opening)``.
    """

    name: str
    triangles: np.ndarray
    parts: tuple[GunPart, ...]
    tcp: np.ndarray
    opening: float
    part_of: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        index = np.empty(self.triangles.shape[0], dtype=np.int32)
        for i, p in enumerate(self.parts):
            index[p.start : p.stop] = i
        object.__setattr__(self, "part_of", index)

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def axis(self) -> np.ndarray:
        """The electrode axis (unit, mesh coordinates): the TCP frame's z axis."""
        return np.asarray(self.tcp[:3, 2], dtype=np.float64)

    @property
    def tcp_position(self) -> np.ndarray:
        return np.asarray(self.tcp[:3, 3], dtype=np.float64)

    @property
    def tcp_quaternion(self) -> np.ndarray:
        """The TCP frame's rotation as a unit quaternion (w, x, y, z), w >= 0."""
        return quaternion_of_matrix(self.tcp[:3, :3])

    @property
    def moving_tip(self) -> np.ndarray:
        """The open moving electrode's tip, mesh coordinates."""
        return self.tcp_position + self.opening * self.axis

    def part(self, name: str) -> GunPart:
        for p in self.parts:
            if p.name == name:
                return p
        raise KeyError(name)

    def part_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parts)

    def in_tcp_frame(self, closed: bool = False) -> np.ndarray:
        """The triangles in the TCP frame (``inverse(tcp)`` applied): the frame every pose
        places. ``closed``: the moving parts shifted by ``-opening`` along the axis."""
        inv = np.linalg.inv(self.tcp)
        tri = self.triangles @ inv[:3, :3].T + inv[:3, 3]
        if closed:
            tri = tri.copy()
            for p in self.parts:
                if p.moving:
                    tri[p.start : p.stop, :, 2] -= self.opening
        return tri

    def radius(self) -> float:
        """Largest distance of any vertex from the TCP, mm (the gun's reach round its TCP)."""
        pts = self.triangles.reshape(-1, 3) - self.tcp_position
        return float(np.sqrt((pts * pts).sum(axis=1)).max())

    def same_as(self, other: Gun, atol: float = 0.0) -> bool:
        """Same name, parts, opening, TCP and triangles (within ``atol`` mm)."""
        return (
            self.name == other.name
            and self.parts == other.parts
            and abs(self.opening - other.opening) <= max(atol, 1e-12)
            and self.triangles.shape == other.triangles.shape
            and bool(np.allclose(self.tcp, other.tcp, rtol=0.0, atol=max(atol, 1e-9)))
            and bool(np.allclose(self.triangles, other.triangles, rtol=0.0, atol=atol))
        )
