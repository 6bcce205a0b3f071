"""Gun accessibility at a weld against an independent brute force: the gun's surface sampled
densely, distances to the workpiece's rectangles computed in closed form (numpy), the rule
applied by hand. Plus hypothesis flange geometries where a clear pose exists or cannot."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

pytest.importorskip("coal")

from weldpath.environment.collision import Collider, TriangleSet, cut_ball
from weldpath.environment.gun_access import (
    UNREACHABLE_REASON,
    GunAccessParams,
    choose_pose,
    free_intervals,
    gun_access,
    prepare_gun_scene,
    search_weld,
    search_welds,
    verify_weld_pose,
)
from weldpath.environment.rules import TOUCH
from weldpath.environment.rules import gun_clear as clear
from weldpath.environment.rules import gun_margins as margins
from weldpath.environment.rules import gun_required as required
from weldpath.inputs.gun import builtin_gun

FAR = 40.0  #: structure distances above this are not needed (clearance + margin cap + H)
H = 2.0  #: sample spacing of the brute force, mm: its distances are within H of the truth
HS = 3.0  #: the same for the gun's structure (the tips use H)
TIP_FAR = TOUCH + 1.5 * H + 1.0  #: tip distances above this decide nothing (TOUCH + 1.5 H)
CELL = 10.0  #: mm: the brute force visits the structure's samples in cells this size

# -- scenes made of rectangles ---------------------------------------------------------------


def rect(
    c: tuple[float, float, float], u: tuple[float, float, float], v: tuple[float, float, float]
) -> np.ndarray:
    """Rectangle centre ``c``, half-axes ``u``, ``v`` (orthogonal): (4, 3) corners."""
    c_, u_, v_ = np.array(c, float), np.array(u, float), np.array(v, float)
    return np.array([c_ - u_ - v_, c_ + u_ - v_, c_ + u_ + v_, c_ - u_ + v_])


def triangles(rects: list[np.ndarray]) -> np.ndarray:
    return np.array([t for r in rects for t in (r[[0, 1, 2]], r[[0, 2, 3]])])


def rect_distance(points: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Exact distance of ``points`` to the rectangle ``r`` (closed form)."""
    c = r.mean(axis=0)
    u, v = (r[1] - r[0]) / 2, (r[3] - r[0]) / 2
    lu, lv = np.linalg.norm(u), np.linalg.norm(v)
    d = points - c
    a = np.clip(d @ (u / lu), -lu, lu)
    b = np.clip(d @ (v / lv), -lv, lv)
    q = c + a[:, None] * (u / lu) + b[:, None] * (v / lv)
    return np.linalg.norm(points - q, axis=1)


def flange_scene(
    width: float = 25.0, wall: float = 50.0, length: float = 200.0, depth: float = 100.0
) -> list:
    """A flange in the plane z = 0 from the wall x = -width/2 to its free edge x = +width/2,
    standing out of a box section ``depth`` mm deep (x -width/2 - depth .. -width/2,
    z -wall .. wall) and 2 * ``length`` long (y); the weld at the origin, normal +z."""
    x0 = -width / 2
    return [
        rect((0.0, 0.0, 0.0), (width / 2, 0, 0), (0, length, 0)),
        rect((x0, 0.0, 0.0), (0, 0, wall), (0, length, 0)),
        rect((x0 - depth / 2, 0.0, wall), (depth / 2, 0, 0), (0, length, 0)),
        rect((x0 - depth / 2, 0.0, -wall), (depth / 2, 0, 0), (0, length, 0)),
        rect((x0 - depth, 0.0, 0.0), (0, 0, wall), (0, length, 0)),
    ]


def sample_points(tri: np.ndarray, h: float = H) -> np.ndarray:
    v, _ = trimesh.remesh.subdivide_to_size(
        tri.reshape(-1, 3), np.arange(len(tri) * 3).reshape(-1, 3), h
    )
    return v


class Oracle:
    """The gun rule by brute force for one gun, from sampled surfaces."""

    def __init__(self, gun_name: str) -> None:
        gun = builtin_gun(gun_name)
        open_, closed = gun.in_tcp_frame(), gun.in_tcp_frame(closed=True)
        s: list[np.ndarray] = []
        t: list[np.ndarray] = []
        for p in gun.parts:
            for tri in [open_[p.start : p.stop]] + ([closed[p.start : p.stop]] if p.moving else []):
                (t if p.tip else s).append(sample_points(tri, H if p.tip else HS))
        self.structure, self.tips = np.concatenate(s), np.concatenate(t)
        self._last: tuple[np.ndarray, cKDTree] | None = None
        # the structure's samples grouped into CELL-mm cells, each with its centre and radius:
        # a cell whose centre is farther than the nearest sample so far plus its radius holds
        # no nearer sample (triangle inequality), so the minimum stays exact
        ijk = np.floor(self.structure / CELL).astype(np.int64)
        ijk -= ijk.min(axis=0)
        span = ijk.max(axis=0) + 1
        keys = (ijk[:, 0] * span[1] + ijk[:, 1]) * span[2] + ijk[:, 2]  # (one integer per cell)
        _, cell, counts = np.unique(keys, return_inverse=True, return_counts=True)
        order = np.argsort(cell.ravel(), kind="stable")
        self._points = self.structure[order]
        self._offsets = np.concatenate([[0], np.cumsum(counts)])
        of = np.repeat(np.arange(len(counts)), counts)
        self._centres = np.add.reduceat(self._points, self._offsets[:-1]) / counts[:, None]
        self._radii = np.zeros(len(counts))
        np.maximum.at(self._radii, of, np.linalg.norm(self._points - self._centres[of], axis=1))

    def _tree(self, near: np.ndarray) -> cKDTree:
        """A k-d tree over ``near``, built once for the poses of one weld (the last array)."""
        if self._last is None or self._last[0] is not near:
            self._last = (near, cKDTree(near))
        return self._last[1]

    @staticmethod
    def near_weld(rects: list[np.ndarray], weld: np.ndarray, exempt: float) -> np.ndarray:
        """The workpiece sampled every H/2 within 120 mm of the weld, the exempt ball left
        out (what the tips must not touch)."""
        wp = []
        for r in rects:
            c, u, v = r.mean(0), (r[1] - r[0]) / 2, (r[3] - r[0]) / 2
            nu = int(np.ceil(2 * np.linalg.norm(u) / (H / 2))) + 1
            nv = int(np.ceil(2 * np.linalg.norm(v) / (H / 2))) + 1
            a, b = np.meshgrid(np.linspace(-1, 1, nu), np.linspace(-1, 1, nv))
            g = c + a.reshape(-1, 1) * u + b.reshape(-1, 1) * v
            d = np.linalg.norm(g - weld, axis=1)
            wp.append(g[(d > exempt) & (d < 120.0)])
        return np.concatenate(wp)

    def distances(
        self, pose: np.ndarray, rects: list[np.ndarray], near: np.ndarray
    ) -> tuple[float, float]:
        """(structure distance, tip distance to ``near``: :meth:`near_weld`); structure
        distances above :data:`FAR` are reported as ``FAR`` (points farther than that from the
        scene's bounding box are not measured), tip distances above :data:`TIP_FAR` as inf.
        The structure's minimum is over every sample, visited nearest cell first: the cells
        left unvisited cannot hold a nearer one."""
        rot, shift = pose[:3, :3].T, pose[:3, 3]
        allp = np.concatenate(rects)
        lo, hi = allp.min(axis=0) - FAR, allp.max(axis=0) + FAR
        centres = self._centres @ rot + shift
        bound = np.min([rect_distance(centres, r) for r in rects], axis=0) - self._radii - 1e-9
        ds = FAR
        for block in np.array_split(np.argsort(bound), max(1, len(bound) // 64)):
            block = block[bound[block] < ds]
            if not len(block):
                break
            rows = np.concatenate(
                [np.arange(self._offsets[c], self._offsets[c + 1]) for c in block]
            )
            ps = self._points[rows] @ rot + shift
            ps = ps[((ps >= lo) & (ps <= hi)).all(axis=1)]
            if len(ps):
                ds = min([ds] + [float(rect_distance(ps, r).min()) for r in rects])
        pt = self.tips @ rot + shift
        # the closest pair of tip and workpiece samples (the tree over the larger set, once)
        # (tip distances above TIP_FAR come back as inf: every use compares them below it)
        dt = math.inf
        if len(near):
            dt = float(np.min(self._tree(near).query(pt, distance_upper_bound=TIP_FAR)[0]))
        return ds, dt


@pytest.fixture(scope="module")
def oracle() -> Oracle:
    return Oracle("c-gun")


def scene_of(rects: list[np.ndarray], gun: str = "c-gun"):
    tri = triangles(rects)
    return prepare_gun_scene(builtin_gun(gun), tri, np.zeros(len(tri), np.int32), ("flange",))


# -- the collision wrapper -------------------------------------------------------------------


def test_collider_distance_and_margin_match_brute_force() -> None:
    rng = np.random.default_rng(3)
    box = trimesh.creation.box(extents=(40, 20, 10))
    moving = TriangleSet(np.asarray(box.triangles), np.zeros(12, np.int32), ("box",))
    rects = flange_scene()
    col = Collider.of_workpiece(triangles(rects), None, ["flange"])
    pts = sample_points(np.asarray(box.triangles), 1.0)
    poses = []
    for _ in range(40):
        t = trimesh.transformations.random_rotation_matrix(rng.random(3))
        t[:3, 3] = rng.uniform([-60, -50, -70], [60, 50, 70])
        poses.append(t)
    poses_ = np.array(poses)
    d = col.distance(moving, poses_)[0]
    for margin in (0.0, 5.0, 12.0):
        hit = col.collide(moving, poses_, margin).hit
        ok = np.abs(d - margin) > 1e-6
        assert np.array_equal(hit[ok], (d < margin)[ok] | ((d == 0) & (margin == 0))[ok])
    for pose, dist in zip(poses_, d):
        p = pts @ pose[:3, :3].T + pose[:3, 3]
        brute = min(float(rect_distance(p, r).min()) for r in rects)
        assert (dist <= brute + 1e-6 and dist >= brute - 1.0 - 1e-6) or (dist == 0 and brute < 1)


def test_cut_ball_keeps_everything_outside_the_ball() -> None:
    rects = flange_scene()
    tri = triangles(rects)
    centre, radius = np.array([0.0, 0.0, 0.0]), 10.0
    kept, _ = cut_ball(tri, np.zeros(len(tri), np.int32), centre, radius, 1.0)
    # nothing kept reaches into the ball by more than one edge length
    closest = trimesh.triangles.closest_point(kept, np.zeros((len(kept), 3)))
    assert np.linalg.norm(closest, axis=1).min() >= radius - 1.0 - 1e-9
    # every point of the workpiece outside the ball is still covered
    grid = np.array(
        [[x, y, 0.0] for x in np.linspace(-12.5, 12.5, 26) for y in np.linspace(-30, 30, 61)]
    )
    grid = grid[np.linalg.norm(grid, axis=1) > radius]
    m = trimesh.Trimesh(**trimesh.triangles.to_kwargs(kept))
    assert trimesh.proximity.closest_point(m, grid)[1].max() < 1e-6


def test_local_colliders_are_kept_and_equal_to_fresh_ones() -> None:
    """Collider.local gives the same collider for the same neighbourhood (built once, not
    again per move checked there), equal to one made afresh, and keeps a bounded number."""
    rects = flange_scene()
    col = Collider.of_workpiece(triangles(rects), None, ["flange"])
    centre = np.array([0.0, 10.0, 0.0])
    a = col.local(centre, 60.0, 10.0)
    assert col.local(centre.copy(), 60.0, 10.0) is a
    fresh = Collider.of_workpiece(triangles(rects), None, ["flange"]).local(centre, 60.0, 10.0)
    np.testing.assert_array_equal(a.fixed.triangles, fresh.fixed.triangles)
    np.testing.assert_array_equal(a.fixed.label, fresh.fixed.label)
    assert col.local(centre, 60.0, 5.0) is not a  # another exempt ball, another collider
    for k in range(Collider.LOCAL_CACHE + 5):
        col.local(np.array([0.0, float(k), 0.0]), 30.0, 5.0)
    assert len(col._locals) <= Collider.LOCAL_CACHE
    assert col.local(centre, 60.0, 10.0) is not a  # (dropped by then, made again)


def test_gun_rule() -> None:
    need = required(np.array([False, True]), 5.0)
    np.testing.assert_allclose(need, [5.0, TOUCH])
    d = np.array([[6.0, 0.5], [4.0, 3.0], [9.0, 0.0]])
    m, part = margins(d, need)
    np.testing.assert_allclose(m, [0.49, -1.0, -TOUCH])
    assert part.tolist() == [1, 0, 1]
    assert clear(d, need).tolist() == [True, False, False]


# -- accessibility against the brute force ---------------------------------------------------


@pytest.mark.parametrize(
    ("width", "wall", "tilt", "turns"), [(30.0, 50.0, 0.0, 12), (34.0, 48.0, 8.0, 6)]
)
def test_access_matches_brute_force(
    oracle: Oracle, width: float, wall: float, tilt: float, turns: int
) -> None:
    rects = flange_scene(width, wall, length=150.0, depth=400.0)
    scene = scene_of(rects)
    params = GunAccessParams(tilt_max=tilt, rotations=turns)
    weld, normal = np.zeros(3), np.array([0.0, 0.0, 1.0])
    w = search_weld(scene, weld, normal, params)
    decided = {True: 0, False: 0}
    near = oracle.near_weld(rects, weld, params.exempt_radius)
    for i, pose in enumerate(w.poses()):
        ds, dt = oracle.distances(pose, rects, near)
        # the brute force over-estimates by at most H (structure) / 1.5 H (tips, both sampled)
        sure_clear = ds - HS > params.gun_clearance + 1e-6 and dt - 1.5 * H > TOUCH
        sure_blocked = ds < params.gun_clearance - 1e-6 or dt < TOUCH - 1e-9
        if sure_clear or sure_blocked:
            assert bool(w.clear[i]) == sure_clear, (i, ds, dt)
            decided[sure_clear] += 1
        if w.clear[i]:
            assert w.margin[i] <= min(ds - params.gun_clearance, params.margin_cap) + 1e-6
    assert decided[True] >= 3 and decided[False] >= 3  # the test can fail either way
    # the free angles: contiguous runs, the throat towards the free edge (+x) among them
    iv = free_intervals(w, params.rotations)
    assert iv and any(a <= 0.0 <= b or a <= 360.0 <= b for a, b in iv)


def test_closed_walls_block_every_orientation() -> None:
    """A sheet between two walls 30 mm away on both sides: the electrodes alone are longer,
    so no orientation is clear; the reason, best clearance and part are given."""
    big = 600.0
    rects = [
        rect((0, 0, 0), (big, 0, 0), (0, big, 0)),
        rect((0, 0, 30), (big, 0, 0), (0, big, 0)),
        rect((0, 0, -30), (big, 0, 0), (0, big, 0)),
    ]
    scene = scene_of(rects)
    acc = gun_access(
        scene, ["w1"], np.zeros((1, 3)), np.array([[0, 0, 1.0]]), GunAccessParams(tilt_max=10.0)
    )[0]
    assert not acc.reachable and acc.reason == UNREACHABLE_REASON
    assert acc.best_clearance == 0.0 and acc.part in {
        "fixed_electrode",
        "moving_electrode",
        "rod",
        "frame",
    }
    assert acc.obstacle == "flange" and acc.free_intervals == () and acc.free_degrees == 0


def _rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    return trimesh.transformations.euler_matrix(rx, ry, rz)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    width=st.floats(24.0, 40.0),
    wall=st.floats(10.0, 52.0),
    angles=st.tuples(*[st.floats(-math.pi, math.pi)] * 3),
    shift=st.tuples(*[st.floats(-500.0, 500.0)] * 3),
)
def test_a_clear_pose_is_found_where_one_exists(
    oracle: Oracle, width: float, wall: float, angles: tuple, shift: tuple
) -> None:
    """Flange on a box section lower than the arms' gap (a C-gun fits with its throat over
    the free edge), in any position and orientation: the search finds a pose, and the brute
    force confirms it."""
    t = _rotation(*angles)
    t[:3, 3] = shift
    rects = [r @ t[:3, :3].T + t[:3, 3] for r in flange_scene(width, wall)]
    weld, normal = t[:3, 3].copy(), t[:3, 2].copy()
    params = GunAccessParams(rotations=36)
    acc = gun_access(scene_of(rects), ["w"], weld[None], normal[None], params)[0]
    assert acc.reachable, (acc.best_clearance, acc.part)
    assert acc.pose is not None
    ds, dt = oracle.distances(acc.pose, rects, oracle.near_weld(rects, weld, params.exempt_radius))
    assert ds >= params.gun_clearance - 1e-6 and dt >= TOUCH - 1e-9
    assert acc.margin == pytest.approx(ds - params.gun_clearance, abs=HS)
    # (flip: the axis round +normal where that side is chosen)
    np.testing.assert_allclose(acc.pose[:3, 2], normal if acc.flipped else -normal, atol=1e-9)
    np.testing.assert_allclose(acc.pose[:3, 3], weld)


def test_flip_welds_from_the_other_side(oracle: Oracle) -> None:
    """A plate 120 mm over the flange leaves room for the gun only with its axis pointing
    down: a weld whose normal points down is unreachable without flip and reached with it
    (axis round +normal, ``flipped``), the brute force confirming the pose."""
    rects = [*flange_scene(), rect((60.0, 0.0, 120.0), (100, 0, 0), (0, 400, 0))]
    scene = scene_of(rects)
    down = np.array([[0.0, 0.0, -1.0]])
    strict = gun_access(scene, ["w"], np.zeros((1, 3)), down, GunAccessParams(flip=False))[0]
    assert not strict.reachable
    params = GunAccessParams()
    acc = gun_access(scene, ["w"], np.zeros((1, 3)), down, params)[0]
    assert acc.reachable and acc.flipped and acc.pose is not None
    np.testing.assert_allclose(acc.pose[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)
    ds, dt = oracle.distances(acc.pose, rects, oracle.near_weld(rects, np.zeros(3), 10.0))
    assert ds >= params.gun_clearance - 1e-6 and dt >= TOUCH - 1e-9


def test_neighbours_with_opposite_normals_keep_the_gun_on_one_side() -> None:
    """Three welds along one flange whose normals alternate (as biw's two-sided flanges
    pick them): with flip the gun keeps one axis for all three (the middle one flipped), so
    the legs between them need not turn it over; without flip it turns over twice."""
    scene = scene_of(flange_scene())
    pos = np.array([[0.0, -45.0, 0.0], [0.0, 0.0, 0.0], [0.0, 45.0, 0.0]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    acc = gun_access(scene, ["a", "b", "c"], pos, normals, GunAccessParams())
    assert all(a.pose is not None for a in acc)
    z = np.array([a.pose[:3, 2] for a in acc if a.pose is not None])
    np.testing.assert_allclose(z, np.tile(z[0], (3, 1)), atol=1e-9)
    assert [a.flipped for a in acc] in ([False, True, False], [True, False, True])
    strict = gun_access(scene, ["a", "b", "c"], pos, normals, GunAccessParams(flip=False))
    zs = np.array([a.pose[:3, 2] for a in strict if a.pose is not None])
    np.testing.assert_allclose(zs, -normals, atol=1e-9)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    gap=st.floats(12.0, 50.0),
    angles=st.tuples(*[st.floats(-math.pi, math.pi)] * 3),
    tilt=st.sampled_from([0.0, 10.0, 20.0]),
)
def test_no_pose_where_none_exists(gap: float, angles: tuple, tilt: float) -> None:
    """A flange between two walls closer than the electrodes are long (60 mm): unreachable."""
    t = _rotation(*angles)
    big = 700.0
    local = [
        rect((0, 0, 0), (big, 0, 0), (0, big, 0)),
        rect((0, 0, gap), (big, 0, 0), (0, big, 0)),
        rect((0, 0, -gap), (big, 0, 0), (0, big, 0)),
    ]
    rects = [r @ t[:3, :3].T for r in local]
    acc = gun_access(
        scene_of(rects), ["w"], np.zeros((1, 3)), t[None, :3, 2], GunAccessParams(tilt_max=tilt)
    )[0]
    assert not acc.reachable and acc.reason == UNREACHABLE_REASON


def test_choice_continues_from_the_previous_pose_and_is_deterministic(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    rects = flange_scene()
    scene = scene_of(rects)
    params = GunAccessParams(margin_cap=1.0)  # every clear pose counts as roomy enough
    w = search_weld(scene, np.zeros(3), np.array([0, 0, 1.0]), params)
    roomy = np.flatnonzero(w.clear & (w.margin >= params.margin_cap))
    assert len(roomy) >= 2
    for i in roomy[[0, -1]]:
        assert choose_pose(w, w.candidates.rotations[i], params) == i
    # the same welds searched in two processes give the same verdicts (4 welds go to the
    # processes at 2 welds a worker; by default fewer than 4 a worker stay in this process)
    import weldpath.environment.gun_access as ga

    monkeypatch.setattr(ga, "SERIAL_PER_WORKER", 2)
    pos = np.array([[0.0, 0, 0], [0.0, 50, 0], [0, -50, 0], [0, 100, 0]])
    nor = np.tile([0, 0, 1.0], (4, 1))
    one = search_welds(scene, pos, nor, params)
    import weldpath.util.pool as pool

    pools: list[object] = []
    context = pool.pool_context

    def counted() -> object:
        pools.append(context())
        return pools[-1]

    monkeypatch.setattr(pool, "pool_context", counted)
    two = search_welds(scene, pos, nor, params, workers=2, gun=builtin_gun("c-gun"))
    assert pools  # (searched in worker processes)
    for a, b in zip(one, two):
        assert np.array_equal(a.clear, b.clear)
        np.testing.assert_array_equal(a.margin, b.margin)


def test_free_intervals_wrap_round() -> None:
    rects = flange_scene()
    w = search_weld(scene_of(rects), np.zeros(3), np.array([0, 0, 1.0]), GunAccessParams())
    iv = free_intervals(w, 36)
    free = np.zeros(36, bool)
    free[w.candidates.rotation_index[w.clear]] = True
    covered = np.zeros(36, bool)
    for a, b in iv:
        for k in range(round(a / 10), round(b / 10) + 1):
            covered[k % 36] = True
    assert np.array_equal(covered, free)
    assert all(a < 360 for a, _ in iv)


def test_part_by_part_check_agrees_with_the_search() -> None:
    """verify_weld_pose (exact distances per part, the rule function) gives the search's
    verdict at every candidate, and names the part when a pose is turned into the wall."""
    rects = flange_scene(30.0, 50.0, length=150.0, depth=400.0)
    scene = scene_of(rects)
    gun = builtin_gun("c-gun")
    params = GunAccessParams(rotations=12)
    w = search_weld(scene, np.zeros(3), np.array([0, 0, 1.0]), params)
    assert w.clear.any() and not w.clear.all()
    for i, pose in enumerate(w.poses()):
        v = verify_weld_pose(scene, gun, pose, np.zeros(3), params)
        if abs(v.margin) > 1e-6:
            assert v.clear == bool(w.clear[i]), (i, v)
        if v.clear:
            assert v.margin == pytest.approx(
                min(d - params.gun_clearance for n, d in v.distances.items() if "tip" not in n)
                if v.part not in ("fixed_tip", "moving_tip")
                else v.margin
            )
    blocked = int(np.flatnonzero(~w.clear)[0])
    v = verify_weld_pose(scene, gun, w.poses()[blocked], np.zeros(3), params)
    assert not v.clear and v.part in gun.part_names() and v.obstacle == "flange"
