"""The generated ``biw-closed`` scene: closed sheets welded on both sides, biw left unchanged."""

from __future__ import annotations

import hashlib
import itertools
from pathlib import Path

import numpy as np
import pytest
import trimesh

from weldpath.environment import ClearanceChecker, Environment, EnvironmentParams, build_environment
from weldpath.environment.grid import GridParams, VoxelGrid, build_grid
from weldpath.environment.relaxed import RelaxedSpace
from weldpath.environment.virtual import snap_joint
from weldpath.errors import JointError, ParameterError
from weldpath.inputs.joints import Joint
from weldpath.inputs.mesh import Workpiece
from weldpath.local import plan_path
from weldpath.scenes import biw, get_scene, write_scene
from weldpath.scenes.biw_layout import QUARTER_WINDOW, Y_SKIN, rear_aperture
from weldpath.scenes.geometry import concatenate

#: sha256 of ``weldpath scene biw --welds 50 --seed 0`` files, recorded before biw-closed was
#: added: the variant must not change a byte of biw
BIW_50_SHA256 = {
    "body.stl": "a0da57d760bbdf43931dab9a2ad4d4bb29d9b8bac4f2e76f26f88b49bd55a6f8",
    "panels.stl": "bb80850314d715bdd23f9dcbc71271bbe38a0ddf1a6d04713afdc7763040b585",
    "joints.csv": "4b4a59d519b28b70a9d435d76c38ad483ea4b93b6398f16d6b9dd60272b258c2",
}
STIFFENERS = ("roof_bow", "floor_stiffener", "side_stiffener")


def _is_stiffener(name: str) -> bool:
    return name.startswith(STIFFENERS)


@pytest.fixture(scope="module")
def model() -> biw.BiwModel:
    return biw.build_biw(closed=True)


@pytest.fixture(scope="module")
def whole(model: biw.BiwModel) -> trimesh.Trimesh:
    return concatenate(list(model.meshes().values()))


def _roof_pair(model: biw.BiwModel) -> tuple[Joint, Joint]:
    """Two welds at one site of the middle roof bow's flange: from above and from below."""
    line = model.part("roof_bow1").lines[0]
    (p,), (n,) = line.sample(np.array([line.length / 2]))
    return Joint("above", p, n * np.sign(n[2])), Joint("below", p, -n * np.sign(n[2]))


@pytest.fixture(scope="module")
def grid(whole: trimesh.Trimesh) -> VoxelGrid:
    """The whole body's 5 mm grid (about 92 M cells, a few seconds)."""
    return build_grid(whole.triangles, whole.bounds, GridParams())


@pytest.fixture(scope="module")
def env(model: biw.BiwModel, whole: trimesh.Trimesh) -> Environment:
    """The whole body at a coarse 10 mm cell (11 M cells, fast) with the roof pair; the leg
    planned on it is checked against the exact clearance."""
    params = EnvironmentParams(grid=GridParams(cell=10.0), coarse_block=8)
    return build_environment(
        Workpiece.from_triangles(whole.triangles), list(_roof_pair(model)), params
    )


def test_biw_files_are_unchanged() -> None:
    files = biw.biw_files(50, 0)
    assert {k: hashlib.sha256(v).hexdigest() for k, v in files.items()} == BIW_50_SHA256


def test_builds_with_closed_body_sides(model: biw.BiwModel, whole: trimesh.Trimesh) -> None:
    plain = concatenate(list(biw.build_biw().meshes().values()))
    assert np.allclose(whole.extents, plain.extents)  # same body, same size
    assert len(whole.faces) > len(plain.faces)
    # the rear door aperture and the quarter window are metal in biw-closed, holes in biw
    x0, x1, z0, z1 = QUARTER_WINDOW
    centres = [rear_aperture().mean(axis=0), np.array([(x0 + x1) / 2, (z0 + z1) / 2])]
    pts = np.array([[x, s * Y_SKIN, z] for x, z in centres for s in (1, -1)]) + biw.OFFSET
    closed = ClearanceChecker.build(whole.triangles, radius=50.0).point_distance(pts)
    open_ = ClearanceChecker.build(plain.triangles, radius=50.0).point_distance(pts)
    assert closed.max() < 1e-6 and open_.min() > 40.0
    # biw's box sections are all there and still closed; the stiffeners are open channels
    shells = [p for p in model.body if p.shell is not None]
    assert {p.name for p in shells} == {p.name for p in biw.build_biw().body if p.shell}
    assert all(p.shell is not None and p.shell.is_watertight for p in shells)
    stiffeners = [p for p in model.body if _is_stiffener(p.name)]
    assert len(stiffeners) == 3 + 2 * 3  # roof bows, floor + 2 side stiffeners per side
    assert not any(p.mesh.is_watertight for p in stiffeners)


def test_welds_on_both_sides_of_the_closed_sheets(whole: trimesh.Trimesh) -> None:
    welds = biw.sample_welds(4000, 1, closed=True)
    again = biw.sample_welds(4000, 1, closed=True)
    assert welds.ids == again.ids and np.array_equal(welds.positions, again.positions)
    assert np.array_equal(welds.normals, again.normals)
    checker = ClearanceChecker.build(whole.triangles, radius=1.0)
    assert checker.point_distance(welds.positions).max() < 1e-6
    lines = np.array(welds.lines)
    assert welds.sealed.sum() == 120 and all(
        n.startswith("sill_inside") for n in lines[welds.sealed]
    )
    on_sheets = np.array([_is_stiffener(n) for n in lines])
    assert on_sheets.mean() > 0.1  # a real share of the welds is on the closed sheets
    for prefix, axis in (("roof_bow", 2), ("floor_stiffener", 2), ("side_stiffener", 1)):
        side = welds.normals[np.char.startswith(lines, prefix), axis]
        assert (side > 0.99).any() and (side < -0.99).any(), prefix
    # the default run has them too, and its biw lines are biw's own
    small = biw.sample_welds(300, 0, closed=True)
    assert sum(_is_stiffener(n) for n in small.lines) >= 30
    assert {n for n in small.lines if not _is_stiffener(n)} <= {
        w.name for w in biw.build_biw().lines
    }
    assert biw.max_welds(closed=True) > biw.max_welds()
    with pytest.raises(ParameterError, match="biw-closed has room"):
        biw.sample_welds(biw.max_welds(closed=True) + 1, closed=True)


def test_every_weld_snaps_but_the_sealed_ones(model: biw.BiwModel, grid: VoxelGrid) -> None:
    """The default 300 welds and every site of the stiffeners' lines, from both sides."""
    welds = biw.sample_welds(300, 0, closed=True)
    for jid, p, n, sealed in zip(welds.ids, welds.positions, welds.normals, welds.sealed):
        if sealed:
            with pytest.raises(JointError):
                snap_joint(grid, Joint(jid, p, n))
        else:
            assert snap_joint(grid, Joint(jid, p, n)).offset <= 15.0
    count = 0
    for line in model.lines:
        if not _is_stiffener(line.name):
            continue
        k = int(line.length // 50.0) + 1
        pos, nrm = line.sample((line.length - (k - 1) * 50.0) / 2 + 50.0 * np.arange(k))
        for p, n in zip(pos, nrm):
            for sign in (1.0, -1.0):
                snap_joint(grid, Joint(line.name, p, sign * n))
                count += 1
    assert count > 800


def test_the_frame_to_panel_channel_is_closed(whole: trimesh.Trimesh, grid: VoxelGrid) -> None:
    """biw leaves 10 mm between the roof rail and sill tubes and the body side outer panel,
    open at the roof and under the kick-up: a point exactly at the clearance passes it.
    biw-closed's seam strips close it at the rail's top and the sill's top, so the proven
    bound between the cabin under the roof rail and the roof above it is the way round."""
    plain = concatenate(list(biw.build_biw().meshes().values()))
    tops = np.array([[2600.0, 885.0, 1390.0], [2000.0, -885.0, 170.0]]) + biw.OFFSET
    closed = ClearanceChecker.build(whole.triangles, radius=50.0).point_distance(tops)
    open_ = ClearanceChecker.build(plain.triangles, radius=50.0).point_distance(tops)
    assert closed.max() < 1e-6 and open_.min() > 4.0
    space = RelaxedSpace(grid, whole.triangles)
    cabin, roof = np.array([2475.0, 770.0, 1335.0]), np.array([2645.0, 700.0, 1400.0])
    res = space.ellipse(cabin, None, roof, None, cap=800.0)
    assert np.linalg.norm(cabin - roof) < 200.0 and res.bound >= 795.0  # (195 with the channel)


def test_a_pair_across_the_roof_is_close_but_far_for_the_torch(env: Environment) -> None:
    above, below = env.virtual_positions()
    assert above[2] > below[2]
    assert np.linalg.norm(above - below) < 50.0
    leg = plan_path(env, above, below)
    assert leg.length > 1000.0  # out to the windscreen or a front door and back
    # and it is a real path: every segment clear of the metal by the clearance (exact test)
    pts = leg.waypoints
    assert all(env.checker.segment_clear(a, b, env.clearance) for a, b in itertools.pairwise(pts))


def test_api_cli_and_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from weldpath.cli.main import main

    monkeypatch.setenv("WELDPATH_CACHE", str(tmp_path / "cache"))
    scene = get_scene("biw-closed", welds=40, seed=2)
    assert scene.unreachable == biw.sample_welds(40, 2, closed=True).sealed_ids
    assert scene.meshes[0].parent.name == "biw-closed-w40-s2"
    files = biw.biw_files(40, 2, closed=True)
    written = write_scene("biw-closed", tmp_path / "out", welds=40, seed=2)
    assert {p.name: p.read_bytes() for p in written} == files
    assert files["joints.csv"] != biw.biw_files(40, 2)["joints.csv"]
    assert (
        main(["scene", "biw-closed", "--welds", "40", "--seed", "2", "--out", str(tmp_path / "c")])
        == 0
    )
    assert (tmp_path / "c" / "panels.stl").read_bytes() == files["panels.stl"]
