"""The ``paper`` part: a sheet-metal reconstruction of the car-body piece of the paper's Fig. 2/3.

The paper publishes only the 15 joints (Table 1), so the panels are designed around them:

* ``A`` lower wall (sill inner face) carrying the double row 1-3 / 4-6, with the floor ``F`` in
  front of it and the sill top ``S`` behind its upper edge;
* ``B`` an upper wall with a free lower flange carrying the sloping row 8-12; its top ``T``
  runs back to the back wall ``W``, which closes the C-section ``S``-``W``-``T``;
* ``P`` the leaning upper panel (pillar side) carrying 7, 13, 14, 15, closing the end of ``B``,
  with a short top flange ``U``.

Every panel face that carries joints is the torch side (open space towards -y / -x). Each panel
passes exactly through its joints: a plane fitted to them plus a small piecewise-linear
displacement along one in-plane axis (fractions of a millimetre).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import ArrayLike

from tools.scenegen.geometry import MeshBuilder, unit
from weldpath.scenes.table1 import TABLE1

Z_FLOOR = 645.0  # floor height
Y_FLOOR = -175.0  # front edge of the floor
Y_BACK = 10.0  # plane of the back wall W
A_TOP_MARGIN = 9.0  # A's top edge above the row 1-2-3
A_END_MARGIN = 30.0  # A beyond joints 3 and 4 along the rows
B_LOW_MARGIN = 8.0  # B's free lower edge below the row 8-12
B_TOP = 30.0  # B's top edge above the line 12-8
B_START = -30.0  # B beyond joint 12 along the row
P_LOWER_Z = 806.0  # free lower edge of P (in front of B)
P_TOP_MARGIN = 25.0  # P's top edge above joint 13
P_FRONT_MARGIN = 18.0  # P beyond joint 7 towards -y
U_DEPTH = 25.0  # top flange of P
PITCH = 10.0  # target spacing of grid lines (mm)


def _joints(*ids: str) -> np.ndarray:
    return np.array([TABLE1[i] for i in ids], dtype=np.float64)


def _plane_normal(points: np.ndarray) -> np.ndarray:
    """Unit normal of the least-squares plane through ``points`` (n, 3)."""
    _, _, vt = np.linalg.svd(points - points.mean(axis=0))
    return vt[2]


def _samples(start: float, stop: float, pitch: float, extra: tuple[float, ...] = ()) -> np.ndarray:
    """Sorted sample values from ``start`` to ``stop`` about ``pitch`` apart, ``extra`` included."""
    count = max(2, int(np.ceil(abs(stop - start) / pitch)) + 1)
    base = np.linspace(start, stop, count)
    keep = [b for b in base if all(abs(b - e) > 0.3 * pitch for e in extra)]
    return np.array(sorted({*keep, start, stop, *extra}))


@dataclass(frozen=True)
class Frame:
    """Panel frame: ``point(a, b, h) = origin + a*e_a + b*e_b + h*normal`` (normal = torch side)."""

    origin: np.ndarray
    e_a: np.ndarray
    e_b: np.ndarray
    normal: np.ndarray

    def point(self, a: ArrayLike, b: ArrayLike, h: ArrayLike) -> np.ndarray:
        ca, cb, ch = (np.asarray(x, float)[..., None] for x in (a, b, h))
        return self.origin + ca * self.e_a + cb * self.e_b + ch * self.normal

    def coords(self, points: np.ndarray) -> np.ndarray:
        rel = np.asarray(points, float) - self.origin
        return np.stack([rel @ self.e_a, rel @ self.e_b, rel @ self.normal], axis=-1)


def _frame(origin: np.ndarray, normal: np.ndarray, along: np.ndarray, torch: np.ndarray) -> Frame:
    """Frame with ``normal`` flipped to the ``torch`` side, e_a along ``along``, e_b upwards."""
    normal = normal if normal @ torch > 0 else -normal
    e_a = unit(along - (along @ normal) * normal)
    e_b = np.cross(normal, e_a)
    e_b = e_b if e_b[2] > 0 else -e_b
    return Frame(origin, e_a, e_b, normal)


def _interp(x: np.ndarray, knots: np.ndarray, values: np.ndarray) -> np.ndarray:
    order = np.argsort(knots)
    return np.interp(x, knots[order], values[order])


@dataclass(frozen=True)
class PartDesign:
    """Panel frames and the displacement knots that put every joint exactly on its panel."""

    a: Frame
    b: Frame
    p: Frame
    a_knots: tuple[np.ndarray, np.ndarray, np.ndarray]  # (u, v, h) of joints 1-6
    b_knots: tuple[np.ndarray, np.ndarray, np.ndarray]  # (L, v, h) of joints 8-12
    p_fold: tuple[float, float]  # (u7, h7): P is folded at u = 0 (joint 14) to reach joint 7

    @classmethod
    def from_table1(cls) -> PartDesign:
        row_a = _joints("1", "2", "3", "4", "5", "6")
        a = _frame(row_a.mean(0), _plane_normal(row_a), row_a[3] - row_a[2], np.array([0, -1, 0]))
        row_b = _joints("8", "9", "10", "11", "12")
        origin_b = row_b[-1]
        b = _frame(origin_b, _plane_normal(row_b), row_b[0] - origin_b, np.array([0, -1, 0]))
        top = _joints("13", "14", "15")
        p_normal = np.cross(top[0] - top[1], top[2] - top[1])
        p = _frame(top[1], unit(p_normal), np.array([0.0, 0.0, 1.0]), np.array([-1, 0, 0]))
        # e_a of P points up the slope; use it as "u" and make e_b point towards +y
        p = Frame(p.origin, p.e_a, p.e_b if p.e_b[1] > 0 else -p.e_b, p.normal)
        a_c, b_c = a.coords(row_a), b.coords(row_b)
        u7, _, h7 = p.coords(_joints("7"))[0]
        return cls(a, b, p, tuple(a_c.T), tuple(b_c.T), (float(u7), float(h7)))

    def a_point(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        ku, _, kh = self.a_knots
        return self.a.point(u, v, _interp(np.asarray(u, float), ku, kh))

    def b_point(self, length: ArrayLike, v: ArrayLike) -> np.ndarray:
        kl, _, kh = self.b_knots
        return self.b.point(length, v, _interp(np.asarray(length, float), kl, kh))

    def p_point(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        along = np.asarray(u, float)
        u7, h7 = self.p_fold
        return self.p.point(along, v, np.where(along < 0.0, h7 * along / u7, 0.0))

    def torch_normal(self, joint_id: str) -> np.ndarray:
        """Nominal torch-side normal of the panel that carries ``joint_id``."""
        number = int(joint_id)
        if number <= 6:
            return self.a.normal
        if 8 <= number <= 12:
            return self.b.normal
        return self.p.normal


def _solve_linear(func: Callable[[float], float], target: float) -> float:
    """Root of ``func(x) = target`` for a function linear in x (two evaluations)."""
    f0, f1 = func(0.0), func(1.0)
    return (target - f0) / (f1 - f0)


def _a_height(design: PartDesign, u: float, v: float) -> float:
    """Height z of the lower wall A at panel coordinates (u, v)."""
    return float(design.a_point(u, v)[2])


def build_part(design: PartDesign | None = None) -> trimesh.Trimesh:
    """Triangulate the whole part as one connected open surface (mm, Table 1 frame)."""
    d = design or PartDesign.from_table1()
    mb = MeshBuilder()

    # --- P: leaning upper panel; its seam columns are shared with B and T -------------------
    # seam column v_s: where P meets B's plane beyond joint 8 (B-frame height h8), at joint 7's
    # height; P and B meet along an almost straight line, the last B strip absorbs < 0.5 mm.
    h8 = float(d.b_knots[2][0])
    u7 = d.p_fold[0]
    v_s = _solve_linear(lambda v: float(d.b.coords(d.p_point(u7, v))[2]), h8)
    u_t = _solve_linear(lambda u: float(d.b.coords(d.p_point(u, v_s))[1]), B_TOP)
    u_lo = _solve_linear(lambda u: float(d.p_point(u, v_s)[2]), P_LOWER_Z)
    u13 = float(d.p.coords(_joints("13"))[0, 0])
    v7 = float(d.p.coords(_joints("7"))[0, 1])
    v_back = _solve_linear(lambda v: float(d.p_point(u_t, v)[1]), Y_BACK)
    n_b = 6  # points across B
    u_seam = np.linspace(u_lo, u_t, n_b)
    u_all = np.concatenate([u_seam, _samples(u_t, u13 + P_TOP_MARGIN, PITCH, (0.0,))[1:]])
    v_front = _samples(v7 - P_FRONT_MARGIN, v_s, PITCH)
    v_rear = _samples(v_s, v_back, PITCH)
    v_all = np.concatenate([v_front, v_rear[1:]])
    p_grid = d.p_point(u_all[None, :], v_all[:, None])  # (len(v), len(u), 3)
    keep = np.ones((len(v_all) - 1, len(u_all) - 1), bool)
    keep[len(v_front) - 1 :, : n_b - 1] = False  # notch behind B, below its top T
    mb.grid(list(p_grid), keep)
    seam_b = p_grid[len(v_front) - 1, :n_b]  # B's end cross-line
    seam_t = p_grid[len(v_front) - 1 :, n_b - 1]  # T's end cross-line (from B's top to W)
    top_row = p_grid[:, -1]
    mb.grid([top_row, top_row + np.array([U_DEPTH, 0.0, 0.0])])

    # --- B: upper wall, free lower flange under the row 8-12, chamfered into P ---------------
    kl, kv, _ = d.b_knots
    l8 = float(kl[0])
    lengths = _samples(B_START, l8, PITCH, tuple(float(x) for x in kl))
    b_lines = []
    for length in lengths:
        low = float(_interp(np.array(length), kl, kv)) - B_LOW_MARGIN
        b_lines.append(d.b_point(np.full(n_b, length), np.linspace(low, B_TOP, n_b)))
    last = b_lines[-1]  # beyond joint 8, B is flat: blend the cross-lines into the seam
    for w in (0.25, 0.5, 0.75):
        b_lines.append((1 - w) * last + w * seam_b)
    b_lines.append(seam_b)
    mb.grid(b_lines)

    # --- T: top of B back to the wall W; its last cross-line lies on P ------------------------
    n_t = len(seam_t)
    t_lines = []
    for line in b_lines[:-1]:
        start = line[-1]
        end = np.array([start[0], Y_BACK, start[2]])
        t_lines.append(np.linspace(start, end, n_t))
    t_lines.append(seam_t)
    mb.grid(t_lines)
    t_back = np.array([line[-1] for line in t_lines])

    # --- A: lower wall with the double row, floor F in front, sill top S behind ---------------
    ku, kv_a, _ = d.a_knots
    top_row_fit = np.polyfit(ku[:3], kv_a[:3], 1)
    u_a = _samples(
        ku.min() - A_END_MARGIN, ku.max() + A_END_MARGIN, PITCH, tuple(float(x) for x in ku)
    )
    n_a = 6
    a_lines = []
    for u in u_a:
        v_top = float(np.polyval(top_row_fit, u)) + A_TOP_MARGIN
        v_bot = _solve_linear(functools.partial(_a_height, d, u), Z_FLOOR)
        a_lines.append(d.a_point(np.full(n_a, u), np.linspace(v_bot, v_top, n_a)))
    mb.grid(a_lines)
    a_bottom = np.array([line[0] for line in a_lines])
    a_top = np.array([line[-1] for line in a_lines])
    floor_end = a_bottom.copy()
    floor_end[:, 1] = Y_FLOOR
    mb.grid([np.linspace(p0, p1, 10) for p0, p1 in zip(a_bottom, floor_end)])
    sill_end = a_top.copy()
    sill_end[:, 1] = Y_BACK
    mb.grid([np.linspace(p0, p1, 8) for p0, p1 in zip(a_top, sill_end)])

    # --- W: back wall between the sill top and the top of B ----------------------------------
    mb.loft(sill_end, t_back, rows=10)
    return mb.mesh()
