"""On the fixture scene the leg 3 -> 7 has to go round the sill clamp, collision-free."""

from __future__ import annotations

import json

import numpy as np
from tests.cli.helpers import run_cli

from weldpath.environment import ClearanceChecker
from weldpath.inputs import load_workpiece
from weldpath.scenes import get_scene


def test_fixture_3_to_7_goes_round_the_clamp() -> None:
    fixture = json.loads(
        run_cli("path", "--demo", "fixture", "--from", "3", "--to", "7", "--json").stdout
    )
    paper = json.loads(
        run_cli("path", "--demo", "paper", "--from", "3", "--to", "7", "--json").stdout
    )
    assert fixture["status"] == "found" and paper["status"] == "found"
    wp = np.array(fixture["waypoints"])
    a, b = wp[0], wp[-1]
    clamps = ClearanceChecker.build(
        load_workpiece([get_scene("fixture").meshes[1]]).triangles, radius=20.0
    )
    # the straight segment between the virtual joints runs into the clamp ...
    assert clamps.segment_distance(a, b) < 5.0
    # ... the planned leg keeps the clearance from the clamps and from everything else ...
    assert clamps.polyline_clearance(wp) >= 5.0 - 1e-6
    assert fixture["min_clearance"] >= 5.0 - 1e-6
    # ... and the detour costs length compared with the same leg without the fixture
    assert fixture["length"] > paper["length"] + 5.0
    assert len(wp) > 2
