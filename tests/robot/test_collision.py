"""Arm collisions (weldpath.robot.collision): link and gun distances against the real meshes,
the excluded pairs, the displacement bound, and segments checked against dense sampling."""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from weldpath.environment import rules
from weldpath.errors import ParameterError
from weldpath.inputs.gun import Gun, get_gun
from weldpath.inputs.robot import RobotModel, collision_meshes, load_robot
from weldpath.pipeline.arm import ArmParams, tool_frames
from weldpath.robot.collision import (
    GUN,
    NEAR_LINKS,
    ArmCollisionParams,
    ArmScene,
    GunZones,
    displacement_bounds,
)

GunParts = tuple[Gun, np.ndarray, np.ndarray]  #: the gun, its TCP and its mount on the flange

#: a wall 200 mm thick in front of the robot, the arm's zero pose pointing into it
WALL = trimesh.creation.box(extents=(200.0, 3000.0, 3000.0))
WALL.apply_translation((2100.0, 0.0, 1000.0))


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return load_robot("kr210")


@pytest.fixture(scope="module")
def gun_parts(model: RobotModel) -> GunParts:
    gun = get_gun("c-gun")
    tool, mount = tool_frames(ArmParams(name="kr210"), gun)
    assert mount is not None
    return gun, tool, mount


@pytest.fixture(scope="module")
def scene(model: RobotModel, gun_parts: GunParts) -> ArmScene:
    gun, _, mount = gun_parts
    return ArmScene.build(model, np.eye(4), np.asarray(WALL.triangles), gun.triangles, mount)


def _vertices_world(scene: ArmScene, q: np.ndarray) -> list[np.ndarray]:
    """Every body's mesh vertices in the part frame at ``q`` (6,)."""
    poses = scene._poses(q[None])[0]
    out = []
    for b, v in enumerate(scene.vertices):
        out.append(v @ poses[b][:3, :3].T + poses[b][:3, 3])
    return out


def test_link_in_a_box_is_seen_and_a_turned_pose_is_clear(
    model: RobotModel, gun_parts: GunParts
) -> None:
    gun, _, mount = gun_parts
    q = np.zeros(6)
    q[1] = math.radians(-30)
    frames = model.joint_frames(q)
    link2 = collision_meshes(model)["link_2"]
    centre = frames[1] @ np.append(link2.bounds.mean(axis=0), 1.0)  # inside link 2's envelope
    box = trimesh.creation.box(extents=(60.0, 60.0, 60.0))
    box.apply_translation(centre[:3])
    sc = ArmScene.build(model, np.eye(4), np.asarray(box.triangles), gun.triangles, mount)
    turned = q.copy()
    turned[0] = math.pi  # the arm faces the other way
    d = sc.distances(np.array([q, turned]))
    assert d.arm[0] < -20.0  # solid links: the box is 60 mm deep inside, a penetration
    assert sc.bodies[int(d.arm_body[0])] in ("link_2", "link_3")
    assert d.arm[1] > 500.0
    assert list(sc.clear(np.array([q, turned]))) == [False, True]
    # coal's distance is the mesh distance: never above the nearest vertex's distance
    for b, v in enumerate(_vertices_world(sc, turned)):
        if len(v) and b != sc.gun:
            closest = trimesh.proximity.closest_point(box, v)[1].min()
            assert d.arm[1] <= closest + 1e-6


def test_excluded_pairs(scene: ArmScene) -> None:
    names = scene.bodies
    idx = {n: i for i, n in enumerate(names)}
    excl = {(names[u], names[v]) for u, v in scene.excluded}
    for a, b in [("base_link", "link_1"), ("link_1", "link_2"), ("link_5", "link_6")]:
        assert (a, b) in excl
    assert ("link_6", GUN) in excl
    checked = {(names[u], names[v]) for u, v in scene.pairs}
    assert ("base_link", "link_3") in checked and ("link_1", GUN) in checked
    assert not checked & excl
    assert ("link_2", "link_4") in excl and ("link_4", "link_6") in excl  # elbow, wrist
    # every other excluded pair really touches: in the zero pose, or (almost) everywhere
    rng = np.random.default_rng(5)
    poses = scene._poses(rng.uniform(scene.model.lower, scene.model.upper, (40, 6)))
    zero = scene._poses(np.zeros(6))[0]
    for u, v in scene.excluded:
        cu, cv = scene.chain[u], scene.chain[v]
        if cu == cv or (abs(cu - cv) <= NEAR_LINKS and scene.gun not in (u, v)):
            continue
        share = np.mean([scene._pair_hit(u, v, pose, 0.0) for pose in poses])
        assert scene._pair_hit(u, v, zero, 0.0) or share >= 0.85, (names[u], names[v])
    assert idx["gun"] == scene.gun


def test_clear_agrees_with_distances(scene: ArmScene) -> None:
    rng = np.random.default_rng(1)
    m = scene.model
    q = rng.uniform(m.lower, m.upper, (150, 6))
    d = scene.distances(q)
    p = scene.params
    arm_need, self_need = rules.arm_needs(p.arm_clearance, p.self_clearance)
    want = (d.arm >= arm_need) & (d.self_distance >= self_need) & (d.gun >= p.gun_clearance)
    margin = np.minimum.reduce(
        [np.abs(d.arm - arm_need), np.abs(d.self_distance - self_need), np.abs(d.gun - 5.0)]
    )
    firm = margin > 1e-3  # (away from the boundary, where coal's two queries may round apart)
    got = scene.clear(q)
    assert (got[firm] == want[firm]).all()
    assert want.any() and (~want).any()  # both kinds occur in the sample
    assert (d.self_distance < 0).any()  # self collisions occur (solid links: negative)
    exempt = scene.clear(q, gun_exempt=True)
    assert (exempt >= got).all()
    want_exempt = (d.arm >= arm_need) & (d.self_distance >= self_need)
    assert (exempt[firm] == want_exempt[firm]).all()


def test_displacement_bound_holds(scene: ArmScene) -> None:
    """No vertex of any body moves farther than the bound along a joint-space segment."""
    rng = np.random.default_rng(2)
    m = scene.model
    for _ in range(20):
        a = rng.uniform(m.lower, m.upper)
        b = a + rng.uniform(-0.3, 0.3, 6)
        bound = scene.reach @ np.abs(b - a)
        # each step's largest vertex displacement, summed: at most the bound (it holds for
        # every piece of the segment)
        path = np.zeros(len(bound))
        prev = _vertices_world(scene, a)
        for s in np.linspace(0, 1, 41)[1:]:
            cur = _vertices_world(scene, a + s * (b - a))
            step = [np.linalg.norm(c - p, axis=1).max(initial=0.0) for c, p in zip(cur, prev)]
            path += step
            prev = cur
        assert (path <= bound + 1e-6).all()
    # the bound of a body is zero for the joints after its frame, and the base never moves
    assert (scene.reach[0] == 0).all()
    assert scene.reach[1, 1:].max() == 0.0


def test_bound_of_a_point_on_an_axis(model: RobotModel) -> None:
    """A point on joint 6's axis does not move when joint 6 turns."""
    r = displacement_bounds(model, [5], [np.array([[0.0, 0.0, 100.0]])])
    assert r[0, 5] == pytest.approx(0.0, abs=1e-9)
    assert (r[0, :5] > 0).all()


def _dense_clear(scene: ArmScene, a: np.ndarray, b: np.ndarray, step_deg: float) -> bool:
    n = max(1, math.ceil(math.degrees(float(np.abs(b - a).max())) / step_deg))
    q = a + np.linspace(0, 1, n + 1)[:, None] * (b - a)
    return bool(scene.clear(q).all())


#: a post the arm sweeps past near its zero pose
POST = trimesh.creation.box(extents=(150.0, 150.0, 3000.0))
POST.apply_translation((1718.0, -625.0, 1000.0))


@pytest.fixture(scope="module")
def post_scene(model: RobotModel, gun_parts: GunParts) -> ArmScene:
    gun, _, mount = gun_parts
    return ArmScene.build(model, np.eye(4), np.asarray(POST.triangles), gun.triangles, mount)


def test_segment_through_the_post_fails_and_around_it_passes(post_scene: ArmScene) -> None:
    a = np.radians([-20.0, -30.0, 20.0, 0.0, 40.0, 0.0])
    b = a.copy()
    b[0] = math.radians(60.0)  # swings through the post
    v = post_scene.segment_clear(a, b)
    assert not v.clear and 0.0 < v.fraction < 1.0
    assert not _dense_clear(post_scene, a, b, 0.5)
    away = a.copy()
    away[0] = math.radians(-60.0)
    v2 = post_scene.segment_clear(a, away)
    assert v2.clear and v2.least > 0
    assert v2.samples == math.ceil(40.0 / 0.5)


@settings(
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
    st.lists(st.floats(-0.15, 0.15), min_size=6, max_size=6),
)
def test_segment_clear_never_misses_a_dense_collision(
    post_scene: ArmScene, start: list[float], step: list[float]
) -> None:
    """Random short segments round the post: proven clear implies every dense sample (0.05
    degrees apart) is clear; a dense collision implies not proven."""
    base = np.radians([20.0, -30.0, 20.0, 0.0, 40.0, 0.0])
    a = base + np.radians(25.0) * np.array(start)
    b = a + np.array(step)
    v = post_scene.segment_clear(a, b)
    dense = _dense_clear(post_scene, a, b, 0.05)
    if v.clear:
        assert dense
    if not dense:
        assert not v.clear


def test_gun_zones_allow_contact_near_the_weld(model: RobotModel, gun_parts: GunParts) -> None:
    """The gun at a weld on a plate: against the plate it touches (not clear); with the weld's
    zone, measured with the exempt ball cut out, the segment ending there passes."""
    gun, tool, mount = gun_parts
    q = np.radians([0.0, -40.0, 30.0, 0.0, 60.0, 0.0])
    tcp = model.fk(q) @ tool
    weld = tcp[:3, 3]
    z = -tcp[:3, 2]  # the plate across the electrode axis, at the TCP
    plate = trimesh.creation.box(extents=(60.0, 60.0, 2.0))
    frame = np.eye(4)
    frame[:3, :3] = tcp[:3, :3]
    frame[:3, 3] = weld - z * 1.0
    plate.apply_transform(frame)
    sc = ArmScene.build(model, np.eye(4), np.asarray(plate.triangles), gun.triangles, mount)
    d = sc.distances(q[None])
    assert d.gun[0] < 1.0
    a = q + np.radians([0.0, 0.0, 0.0, 0.0, 0.0, 0.5])  # turns the tips in the sheet plane
    assert not sc.segment_clear(a, q).clear
    zones = GunZones(tool, weld[None], near=60.0, exempt=10.0)
    v = sc.segment_clear(a, q, zones=zones)
    assert v.clear, v
    assert sc.segment_clear(a, q, gun_exempt=True).clear


def test_links_without_geometry_are_skipped(
    model: RobotModel, caplog: pytest.LogCaptureFixture
) -> None:
    meshes = collision_meshes(model)
    del meshes["link_4"]
    with caplog.at_level(logging.WARNING):
        sc = ArmScene.build(model, np.eye(4), np.asarray(WALL.triangles), meshes=meshes)
    assert "link_4" in caplog.text
    assert sc.geometry[sc.bodies.index("link_4")] == ()
    assert sc.gun == -1 and GUN not in sc.bodies
    assert all(sc.bodies[u] != "link_4" and sc.bodies[v] != "link_4" for u, v in sc.pairs)
    d = sc.distances(np.zeros((1, 6)))
    assert sc.bodies[int(d.arm_body[0])] != "link_4"


def test_params_are_validated() -> None:
    with pytest.raises(ParameterError):
        ArmCollisionParams(arm_clearance=-1.0)
    with pytest.raises(ParameterError):
        ArmCollisionParams(max_step_deg=0.0)
    assert ArmCollisionParams().max_step_deg == 0.5


def test_reach_keeps_the_preferred_clear_poses_and_tests_each_geometry_once() -> None:
    """reach_at_welds with a collision test: the poses kept are exactly the first ``keep``
    clear ones of the preference order (brute force over every pose), each geometric pose
    (whole turns of an axis alike) is tested once, and a weld with none is ARM_COLLIDES."""
    from weldpath.robot.kinematics import ArmKinematics
    from weldpath.robot.reach import (
        ARM_COLLIDES,
        Placement,
        ReachParams,
        _preference,
        base_from_xyzrz,
        reach_at_welds,
    )

    kin = ArmKinematics(load_robot("irb6700"))
    tool = np.eye(4)
    tool[2, 3] = 300.0
    placement = Placement(base_from_xyzrz("-1800,200,-300,30"), tool)
    rng = np.random.default_rng(3)
    q0 = rng.uniform(0.5 * kin.model.lower, 0.5 * kin.model.upper, (6, 6))
    q0 = q0[np.abs(np.sin(q0[:, 4])) > 0.3][:4]
    tcp = placement.tcp_poses(kin.model.fk(q0))
    cands = [np.array([t @ _rz(a) for a in np.radians(np.arange(0, 360, 45))]) for t in tcp]
    seen: list[np.ndarray] = []

    def clear(q: np.ndarray) -> np.ndarray:
        seen.append(np.round(np.mod(q + math.pi, 2 * math.pi) - math.pi, 6))
        return np.asarray(np.cos(q[:, 3]) * np.cos(q[:, 5]) > 0)  # a whole-turn invariant

    keep = 10
    got = reach_at_welds(kin, placement, cands, ReachParams(keep=keep), clear=clear)
    every = reach_at_welds(kin, placement, cands, ReachParams(keep=0))
    for g, e in zip(got, every):
        assert g.reason is None
        ok = np.cos(e.q[:, 3]) * np.cos(e.q[:, 5]) > 0
        order = _preference(kin, e.q, e.branch)
        want = np.sort(order[ok[order]][:keep])
        np.testing.assert_array_equal(np.sort(g.q, axis=0), np.sort(e.q[want], axis=0))
    tested = np.concatenate(seen)
    assert len(np.unique(tested, axis=0)) == len(tested)  # no geometric pose twice
    none = reach_at_welds(kin, placement, cands[:1], clear=lambda q: np.zeros(len(q), bool))
    assert none[0].reason == ARM_COLLIDES and len(none[0].q) == 0


def _rz(a: float) -> np.ndarray:
    r = np.eye(4)
    r[:2, :2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
    return r


def test_pair_gaps_bound_the_pair_distances(post_scene: ArmScene) -> None:
    """The broad phase's sphere gaps never exceed the exact distance of a checked pair."""
    rng = np.random.default_rng(3)
    lo, hi = post_scene.model.lower, post_scene.model.upper
    q = lo + (hi - lo) * rng.random((12, 6))
    poses = post_scene._poses(q)
    gaps = post_scene.pair_gaps(poses)
    assert gaps.shape == (len(q), len(post_scene.pairs)) and len(post_scene.pairs)
    for i in range(len(q)):
        for k, (u, v) in enumerate(post_scene.pairs):
            assert gaps[i, k] <= post_scene._pair_distance(u, v, poses[i]) + 1e-9
    # and the distances with the broad phase equal those without, where exact
    d = post_scene.distances(q, within=30.0)
    exact = post_scene.distances(q)
    near = exact.self_distance < 30.0
    np.testing.assert_allclose(d.self_distance[near], exact.self_distance[near], atol=1e-9)
    assert (d.self_distance[~near] == 30.0).all()


def test_link_geometry_is_kept_until_a_file_changes(tmp_path: Path) -> None:
    """A scene built again from the same URDF reuses the links' geometry (read and cut into
    convex pieces once); a collision mesh rewritten on disk gives the new geometry."""
    import os

    from weldpath.inputs.robot import load_urdf, write_robot

    files = write_robot("kr210", tmp_path / "kr210")
    urdf = next(f for f in files if f.suffix == ".urdf")
    box = np.zeros((0, 3, 3))
    first = ArmScene.build(load_urdf(urdf), np.eye(4), box)
    again = ArmScene.build(load_urdf(urdf), np.eye(4), box)
    assert all(a is b for a, b in zip(first.geometry, again.geometry))
    mesh = next(f for f in files if f.name == "link_2.stl")
    m = trimesh.load_mesh(mesh)
    m.apply_scale(1.5)
    m.export(mesh)
    os.utime(mesh, ns=(mesh.stat().st_atime_ns, mesh.stat().st_mtime_ns + 10**9))
    changed = ArmScene.build(load_urdf(urdf), np.eye(4), box)
    k = changed.bodies.index("link_2")
    assert changed.geometry[k] is not first.geometry[k]
    assert np.ptp(changed.vertices[k], axis=0).max() == pytest.approx(
        1.5 * np.ptp(first.vertices[k], axis=0).max()
    )
