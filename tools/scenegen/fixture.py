"""The ``fixture`` obstacles: clamps, supports and a locating pin of a welding fixture.

All pieces are closed boxes (the pin a closed prism) standing on one base plate. Three toggle
clamps come from the open side (-y) and grip the part where it has free flange between joints:

* the sill clamp reaches over the lower wall and presses the sill top between joints 1 and 2;
  its arm sits right in the gap the straight 3 -> 7 leg would use;
* the flange clamp grips the free lower flange of the upper wall between joints 11 and 12;
* the pillar clamp grips the free front edge of the leaning panel between joints 7 and 14.

Every joint keeps a clear torch column (15 mm radius, 30 mm along its normal); see the tests.
"""

from __future__ import annotations

import numpy as np
import trimesh

from tools.scenegen.geometry import MeshBuilder, frame_transform
from tools.scenegen.part import (
    A_TOP_MARGIN,
    B_LOW_MARGIN,
    P_FRONT_MARGIN,
    PartDesign,
    _interp,
)
from weldpath.scenes.table1 import TABLE1

BASE_Z = (590.0, 610.0)  # base plate bottom and top
RISER_Y = -205.0  # clamp risers stand in front of the floor's edge
JAW = 12.0  # jaw thickness


def _aabb(mb: MeshBuilder, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> None:
    """Axis-aligned box from corner ``lo`` to corner ``hi``."""
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    transform = np.eye(4)
    transform[:3, 3] = (lo_a + hi_a) / 2
    mb.box(hi_a - lo_a, transform)


def _jaws(mb: MeshBuilder, point, e_a, e_b, normal, size: tuple[float, float]) -> np.ndarray:
    """Two jaws gripping a sheet at ``point``, one each side; return the torch-side face centre."""
    for side in (1.0, -1.0):
        transform = frame_transform(point + side * normal * JAW / 2, e_a, e_b)
        mb.box(np.array([size[0], size[1], JAW]), transform)
    return point + normal * JAW


def _clamp_arm(mb: MeshBuilder, grip: np.ndarray, half: float = 8.0) -> None:
    """A square arm from ``grip`` straight out to -y, and a riser down to the base plate."""
    x, y, z = grip
    _aabb(mb, (x - half, RISER_Y - 10, z - half), (x + half, y, z + half))
    _aabb(mb, (x - half, RISER_Y - 10, BASE_Z[1]), (x + half, RISER_Y + 10, z - half))


def build_fixture(design: PartDesign | None = None) -> trimesh.Trimesh:
    """Triangulate the fixture (closed solids; may touch the part, never cut its torch sides)."""
    d = design or PartDesign.from_table1()
    mb = MeshBuilder()
    _aabb(mb, (1290.0, -260.0, BASE_Z[0]), (1625.0, 40.0, BASE_Z[1]))
    # floor supports (the floor is the plane z = 645) and a locating pin through it
    floor_z = 645.0
    for x0, y0 in ((1335.0, -165.0), (1465.0, -165.0), (1400.0, -110.0)):
        _aabb(mb, (x0, y0, BASE_Z[1]), (x0 + 30.0, y0 + 25.0, floor_z))
    pin = trimesh.creation.cylinder(radius=6.0, height=40.0, sections=16)
    pin.apply_translation((1445.0, -150.0, floor_z))
    pin_block = 1445.0 - 12.0, -150.0 - 12.0
    _aabb(mb, (*pin_block, BASE_Z[1]), (pin_block[0] + 24.0, pin_block[1] + 24.0, floor_z))
    mb.solid(pin)

    # sill clamp: arm over the lower wall A, pad on the sill top between joints 2 and 1
    ku, kv, _ = d.a_knots
    fit = np.polyfit(ku[:3], kv[:3], 1)
    x_c = 1421.0
    u_c = float(_solve_u_for_x(d, x_c, fit))
    sill = d.a_point(u_c, float(np.polyval(fit, u_c)) + A_TOP_MARGIN)
    z_pad, z_arm = float(sill[2]), 708.0
    _aabb(mb, (x_c - 8, -44.0, z_pad), (x_c + 8, -22.0, z_arm))
    _aabb(mb, (x_c - 10, RISER_Y - 10, z_arm), (x_c + 10, -20.0, 752.0))
    _aabb(mb, (x_c - 10, RISER_Y - 10, BASE_Z[1]), (x_c + 10, RISER_Y + 10, z_arm))

    # flange clamp on B's free lower flange, 32 mm from joint 12 along the row
    kl, kvb, _ = d.b_knots
    length = 32.0
    low = float(_interp(np.array(length), kl, kvb)) - B_LOW_MARGIN
    grip_b = d.b_point(length, low + 6.5)
    face = _jaws(mb, grip_b, d.b.e_a, d.b.e_b, d.b.normal, (16.0, 13.0))
    _clamp_arm(mb, face)

    # pillar clamp on P's free front edge, between joints 7 and 14
    v7 = float(d.p.coords(np.array([TABLE1["7"]]))[0, 1])
    grip_p = d.p_point(-34.0, v7 - P_FRONT_MARGIN + 6.0)
    face = _jaws(mb, grip_p, d.p.e_a, d.p.e_b, d.p.normal, (16.0, 12.0))
    _clamp_arm(mb, face)
    return mb.mesh(merge=False)


def _solve_u_for_x(d: PartDesign, x: float, fit: np.ndarray) -> float:
    """A-frame u of the top edge point at world ``x`` (the top edge is straight)."""

    def top_x(u: float) -> float:
        return float(d.a_point(u, float(np.polyval(fit, u)) + A_TOP_MARGIN)[0])

    x0, x1 = top_x(0.0), top_x(1.0)
    return (x - x0) / (x1 - x0)
