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
    GunScene,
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


def _exhaustive_choice(
    scene: GunScene, pose: np.ndarray, params: GunAccessParams, prefer: np.ndarray | None = None
) -> tuple[bool, float, np.ndarray]:
    """The approach choice with every candidate checked to the end (no candidate given up):
    the direction, score and verdict :func:`approach_move` must reproduce."""
    import math

    from weldpath.environment.gun_moves import _row

    weld, z = pose[:3, 3], pose[:3, 2]
    cands = []
    for a in np.linspace(0.0, 2 * math.pi, 12, endpoint=False):
        v = params.approach * (pose[:3, :3] @ np.array([math.cos(a), math.sin(a), 0.0]))
        cands.append((v - BACKOFF * z) / np.linalg.norm(v - BACKOFF * z))
    cands.append(-z)
    best: tuple[bool, float, np.ndarray] | None = None
    for k, d in enumerate(cands):
        pre = pose.copy()
        step = params.approach if k == len(cands) - 1 else math.hypot(params.approach, BACKOFF)
        pre[:3, 3] = weld + step * d
        res = check_tcp_path(scene, [_row(pose), _row(pre)], weld[None], params)
        ok = res.ok and check_tcp_path(scene, [_row(pre), _row(pre)], np.empty((0, 3)), params).ok
        score = res.min_slack
        if prefer is not None and ok:
            turn = math.degrees(math.acos(max(-1.0, min(1.0, float(d @ prefer)))))
            score = min(res.min_slack, params.margin_cap) - params.turn_weight * turn
        if best is None or (ok, score) > best[:2]:
            best = (ok, score, d)
    assert best is not None
    return best


@pytest.mark.parametrize("turn_weight", [0.02, 1.0])
@pytest.mark.parametrize("depth", [60.0, 400.0])
def test_approach_candidates_given_up_early_change_nothing(
    turn_weight: float, depth: float
) -> None:
    """The candidates are checked in the order of their bounds (the slack at the pre-position)
    and each is skipped, or given up at the first sample that rules it out: the choice is the
    one made with every candidate checked to the end in turn, with and without a preferred
    direction."""
    scene = scene_of(flange_scene(30.0, 50.0, length=150.0, depth=depth))
    params = GunAccessParams(approach=60.0, turn_weight=turn_weight)
    acc = gun_access(scene, ["w"], np.zeros((1, 3)), np.array([[0, 0, 1.0]]), params)[0]
    assert acc.pose is not None
    for prefer in (None, np.array([0.0, 1.0, 0.0]), np.array([0.6, -0.8, 0.0])):
        ok, score, d = _exhaustive_choice(scene, acc.pose, params, prefer)
        move = approach_move(scene, acc.pose, params, prefer=prefer)
        assert (move.direction is not None) == ok
        if ok:
            assert move.direction is not None and move.check is not None and move.check.ok
            np.testing.assert_array_equal(move.direction, d)
        if prefer is None:  # (with one, the score is not the slack)
            assert move.slack == score


def test_first_fault_gives_the_same_verdict_and_first_fault() -> None:
    """``first_fault`` stops at the first fault: the same ``ok`` and the same first fault as
    the whole check, on paths that are clear and paths that cross the sheet."""
    params = GunAccessParams(approach=200.0)
    weld = np.array([[100.0, 0.0, 0.0]])
    for x0 in (20.0, 200.0):
        for path in ([row(0.9), row(-0.9)], [row(5.0), row(-3.0), row(4.0)], [row(3.0)] * 2):
            whole = check_tcp_path(sheet_scene(x0), path, weld, params)
            quick = check_tcp_path(sheet_scene(x0), path, weld, params, first_fault=True)
            assert quick.ok == whole.ok
            assert quick.faults == whole.faults[:1]
            assert quick.evaluations <= whole.evaluations
