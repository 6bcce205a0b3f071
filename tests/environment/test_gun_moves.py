"""Gun-clear moves: the TCP path checker (samples plus conservative advancement, so nothing
slips between samples) and the approach / retract direction at a flange."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

pytest.importorskip("coal")

from tests.environment.test_gun_access import flange_scene, rect, scene_of, triangles

from weldpath.environment.gun_access import (
    GunAccessParams,
    gun_access,
    prepare_gun_scene,
)
from weldpath.environment.gun_moves import (
    BACKOFF,
    MAX_STEP,
    approach_move,
    check_tcp_path,
    interpolate,
)
from weldpath.inputs.gun import Gun, GunPart


def thin_gun() -> Gun:
    """A 0.4 mm thin square plate 25-55 mm beside its TCP, and a small tip at the TCP."""
    plate = trimesh.creation.box(extents=(30.0, 20.0, 0.4))
    plate.apply_translation((40.0, 0.0, 0.0))
    tip = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    tip.apply_translation((-1.0, 0.0, -1.0))
    tri = np.concatenate([plate.triangles, tip.triangles])
    parts = (GunPart("body", 0, 12), GunPart("fixed_tip", 12, 24, tip=True))
    return Gun("thin", tri, parts, np.eye(4), 1.0)


def sheet_scene(x0: float):
    sheet = [rect((x0 + 20.0, 0.0, 0.0), (20.0, 0, 0), (0, 20.0, 0))]
    tri = triangles(sheet)
    return prepare_gun_scene(thin_gun(), tri, np.zeros(len(tri), np.int32), ("sheet",))


def row(z: float) -> list[float]:
    return [0.0, 0.0, z, 1.0, 0.0, 0.0, 0.0]


def test_two_clear_samples_straddling_a_sheet_are_caught() -> None:
    """The plate moves 1.8 mm through a sheet: one step (< MAX_STEP), both ends clear of it
    (0.7 mm, more than contact), yet the move crosses it; conservative advancement finds the
    crossing."""
    params = GunAccessParams(approach=200.0)
    weld = np.array([[100.0, 0.0, 0.0]])  # near a weld: the move may come as close as contact
    path = [row(0.9), row(-0.9)]
    assert np.linalg.norm(np.subtract(path[1][:3], path[0][:3])) < MAX_STEP
    res = check_tcp_path(sheet_scene(20.0), path, weld, params)
    assert not res.ok and res.evaluations > 2
    f = res.faults[0]
    assert f.part == "body" and f.obstacle == "sheet" and f.distance < f.need
    z = interpolate(np.array(path[0]), np.array(path[1]), f.s)[2]
    assert abs(z) <= 0.2 + 1e-6  # the fault is where the plate meets the sheet
    # the same move beside the sheet is proved clear
    assert check_tcp_path(sheet_scene(200.0), path, weld, params).ok
    # away from welds the move must keep gun_clearance, which the ends do not
    far = check_tcp_path(
        sheet_scene(200.0),
        [row(0.9), row(-0.9)],
        np.zeros((0, 3)),
        GunAccessParams(gun_clearance=0.5),
    )
    assert far.ok


def test_a_turn_is_sampled_and_advanced_too() -> None:
    """A pure turn (no translation) that swings the plate through the sheet."""
    params = GunAccessParams(approach=200.0)
    c, s = np.cos(np.radians(30) / 2), np.sin(np.radians(30) / 2)
    a = [0.0, 0.0, 10.0, c, s, 0.0, 0.0]  # plate tilted about x, clear above the sheet
    b = [0.0, 0.0, 10.0, c, 0.0, s, 0.0]  # tilted about y: its far end dips below z = 0
    res = check_tcp_path(sheet_scene(20.0), [a, b], np.array([[100.0, 0, 0]]), params)
    assert not res.ok
    ok = check_tcp_path(sheet_scene(20.0), [a, a], np.array([[100.0, 0, 0]]), params)
    assert ok.ok


def test_c_gun_retracts_out_of_the_throat_towards_the_free_edge() -> None:
    rects = flange_scene(30.0, 50.0, length=150.0, depth=400.0)
    scene = scene_of(rects)
    params = GunAccessParams(approach=60.0)
    acc = gun_access(scene, ["w"], np.zeros((1, 3)), np.array([[0, 0, 1.0]]), params)[0]
    assert acc.reachable and acc.pose is not None
    move = approach_move(scene, acc.pose, params)
    assert move.direction is not None and move.check is not None and move.check.ok
    assert not move.along_axis  # the moving tip would cross the sheet (approach > opening)
    # in the sheet's plane, backing off the sheet by BACKOFF over the approach distance
    assert move.direction[2] == pytest.approx(BACKOFF / np.hypot(60.0, BACKOFF))
    assert move.direction[0] > 0.2  # towards the free edge (+x), out of the throat
    # re-checked on its own, the move is clear
    pre = move.pre_pose
    assert pre is not None
    q = acc.quaternion
    assert q is not None
    path = [np.concatenate([acc.pose[:3, 3], q]), np.concatenate([pre[:3, 3], q])]
    assert check_tcp_path(scene, path, np.zeros((1, 3)), params).ok
    # the same move mirrored, towards the wall the flange stands out of, is not
    back = np.concatenate([acc.pose[:3, 3] + (pre[:3, 3] - acc.pose[:3, 3]) * [-1, 1, 1], q])
    assert not check_tcp_path(scene, [path[0], back], np.zeros((1, 3)), params).ok


def test_the_previous_welds_approach_is_preferred_among_the_clear_ones() -> None:
    """With ``prefer`` the approach weighs the turn from that direction (``turn_weight`` per
    degree) against its slack (capped at ``margin_cap``): preferring the roomiest move's own
    direction keeps it; with turns weighed heavily (1 mm per degree, a 30-degree turn worth
    more than the whole cap) a preference either way along the flange gets a clear move
    leaning that way, still out of the throat and proven clear."""
    rects = flange_scene(30.0, 50.0, length=150.0, depth=400.0)
    scene = scene_of(rects)
    params = GunAccessParams(approach=60.0)
    acc = gun_access(scene, ["w"], np.zeros((1, 3)), np.array([[0, 0, 1.0]]), params)[0]
    assert acc.pose is not None and acc.quaternion is not None
    roomy = approach_move(scene, acc.pose, params)
    assert roomy.direction is not None
    same = approach_move(scene, acc.pose, params, prefer=roomy.direction)
    assert same.direction is not None
    np.testing.assert_allclose(same.direction, roomy.direction)
    heavy = GunAccessParams(approach=60.0, turn_weight=1.0)
    q = acc.quaternion
    chosen = []
    for along in (np.array([0.0, 1.0, 0.0]), np.array([0.0, -1.0, 0.0])):  # along the flange
        near = approach_move(scene, acc.pose, heavy, prefer=along)
        assert near.direction is not None and near.pre_pose is not None
        assert near.direction @ along > 0.5  # (clear moves lean either way along the flange)
        assert near.direction[0] > 0.2  # still towards the free edge, out of the throat
        path = [np.concatenate([acc.pose[:3, 3], q]), np.concatenate([near.pre_pose[:3, 3], q])]
        assert check_tcp_path(scene, path, np.zeros((1, 3)), params).ok
        chosen.append(near.direction)
    assert not np.allclose(chosen[0], chosen[1])
