"""The ``biw-closed`` variant of the body in white: long closed sheets welded on both sides.

``biw`` has openings next to most of its weld pairs, so a leg from one side of a sheet to the
other is short. A real body is not like that: its roof, floor pan and body side are closed over
metres, and a pair of welds on the two sides of one of them is close as the crow flies but
metres apart for the torch. This variant adds that to the same body (mm, x back, y left, z up,
before the global :data:`weldpath.scenes.biw.OFFSET`):

* the body side outer panels are closed from the B pillar to the tail: only the front door
  apertures stay open (no rear door aperture, no quarter window);
* three roof bows, hat-section stiffeners under the roof panel across the car (x 2150, 2600,
  3050);
* a floor stiffener per side under the floor pan, along the car (y +-640, x 1120-2980);
* two stiffeners per side on the inside of the closed body side, upright (x 2400 between the
  B and C pillars, x 3150 behind the C pillar).

Each stiffener's two flanges carry weld lines on the sheet, welded from either side of it (the
side is drawn per weld, as on biw's flanges). The nearest opening is 1-2 m away for most of
them: the windscreen and the front door apertures for the roof, the front door apertures for
the floor and the body side, and the tailgate.
"""

from __future__ import annotations

import numpy as np

from weldpath.scenes.biw_layout import (
    CROSS_X,
    SILL_X,
    SILL_Z,
    X_DASH,
    X_KICK,
    Y_SKIN,
    Y_TUBE,
    Z_FLOOR,
    Z_ROOF,
    build_parts,
)
from weldpath.scenes.biw_parts import Part, WeldLine, axis_values, hat_channel, sheet

X, Y, Z = np.eye(3)
ROOF_BOWS = (2150.0, 2600.0, 3050.0)  #: x of the roof bows (centre lines)
ROOF_BOW_Y = 720.0  #: the bows run over |y| <= 720, clear of the roof rails' inboard flanges
FLOOR_STIFFENER_Y = 640.0  #: y of the floor stiffeners (between floor rail and sill)
#: (x, z0, z1) of the upright stiffeners on the inside of the body side
SIDE_STIFFENERS = ((2400.0, 250.0, 1230.0), (3150.0, 360.0, 1230.0))


def _floor_segments() -> tuple[tuple[float, float], ...]:
    """Arc lengths along a floor stiffener of its weld runs, clear of the seat cross members
    (box sections on the floor, 80 mm wide, with 25 mm flanges fore and aft)."""
    x0 = X_DASH + 20.0
    edges = [X_DASH + 35.0]
    for xc in CROSS_X:
        edges += [xc - 90.0, xc + 90.0]
    edges.append(X_KICK - 35.0)
    return tuple((a - x0, b - x0) for a, b in zip(edges[::2], edges[1::2]))


#: (name, x0, x1, z) of the seams where the body side outer panel meets the frame: the roof
#: rail's top and the sill's top, closed over the 10 mm between the frame and the panel
SEAMS = (("roof_seam", 1650.0, 3550.0, Z_ROOF), ("sill_seam", SILL_X[0], SILL_X[1], SILL_Z[1]))
SEAM_PITCH = 50.0


def seam(name: str, x0: float, x1: float, z: float) -> Part:
    """A strip at height ``z`` from the frame's outer face to the body side outer panel."""
    xs = axis_values(x0, x1, SEAM_PITCH)
    ys = np.array([Y_TUBE[1], Y_SKIN])
    pts = np.stack(np.broadcast_arrays(xs[:, None], ys[None, :], np.full((len(xs), 2), z)), -1)
    return sheet(name, pts)


def closed_panels() -> tuple[list[Part], list[Part]]:
    """(right-hand side stiffeners, centre stiffeners) of the closed sheets, with their lines."""
    side = [seam(f"{name}_r", x0, x1, z) for name, x0, x1, z in SEAMS]
    side += [
        hat_channel(
            "floor_stiffener_r",
            np.array([X_DASH + 20.0, FLOOR_STIFFENER_Y, Z_FLOOR]),
            np.array([X_KICK - 20.0, FLOOR_STIFFENER_Y, Z_FLOOR]),
            -Z,
            segments=_floor_segments(),
        )
    ]
    for k, (x, z0, z1) in enumerate(SIDE_STIFFENERS):
        side.append(
            hat_channel(
                f"side_stiffener{k}_r",
                np.array([x, Y_SKIN, z0]),
                np.array([x, Y_SKIN, z1]),
                -Y,
            )
        )
    centre = [
        hat_channel(
            f"roof_bow{k}",
            np.array([x, -ROOF_BOW_Y, Z_ROOF]),
            np.array([x, ROOF_BOW_Y, Z_ROOF]),
            -Z,
        )
        for k, x in enumerate(ROOF_BOWS)
    ]
    return side, centre


def build_closed_parts() -> tuple[list[Part], list[Part], list[WeldLine]]:
    """(body parts, panel parts, all weld lines) of ``biw-closed``: biw's parts with the closed
    body sides, then the stiffeners; biw's lines first, in biw's order, then the new ones."""
    body, panels, lines = build_parts(closed_skin=True)
    side, centre = closed_panels()
    extra = [*side, *(p.mirrored() for p in side), *centre]
    return [*body, *extra], panels, [*lines, *(line for p in extra for line in p.lines)]
