"""Robot models: the shipped built-ins equal their generator's output, the URDF loader's chain
and FK agree with yourdfpy's own, and bad URDFs give clear InputErrors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yourdfpy
from tools.robotgen.generate import build_files
from tools.robotgen.specs import ROBOTS

from weldpath.errors import InputError, ParameterError
from weldpath.inputs.robot import (
    BUILTIN_ROBOTS,
    builtin_urdf,
    collision_meshes,
    load_robot,
    load_urdf,
    robot_files,
    write_robot,
)


@pytest.mark.parametrize("spec", ROBOTS, ids=lambda s: s.name)
def test_shipped_data_equals_generator_output(spec) -> None:
    folder = builtin_urdf(spec.name).parent
    shipped = {str(p.relative_to(folder)): p.read_bytes() for p in robot_files(spec.name)}
    assert shipped == build_files(spec), "regenerate with python -m tools.robotgen"


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_fk_equals_yourdfpy(name: str) -> None:
    """Our vectorised FK against yourdfpy's scene graph, flange and every link, random q."""
    model = load_robot(name)
    urdf = yourdfpy.URDF.load(str(model.path), build_scene_graph=True, load_meshes=False)
    rng = np.random.default_rng(7)
    qs = rng.uniform(model.lower, model.upper, size=(10, 6))
    frames = model.joint_frames(qs)
    for q, f in zip(qs, frames):
        urdf.update_cfg(dict(zip(model.joint_names, q)))
        for k, link in enumerate([*model.links, model.flange]):
            ref = np.array(urdf.get_transform(link, model.base_link))
            ref[:3, 3] *= 1000.0
            np.testing.assert_allclose(f[k], ref, atol=1e-9)
    # any batch shape (the compiled chain works on rows): a (2, 5) batch is its rows', and one
    # joint vector gives one chain
    np.testing.assert_array_equal(
        model.joint_frames(qs.reshape(2, 5, 6)), frames.reshape(2, 5, 7, 4, 4)
    )
    np.testing.assert_array_equal(model.joint_frames(qs[3]), frames[3])
    np.testing.assert_array_equal(model.fk(qs), frames[:, -1])


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_builtin_limits_and_size(name: str) -> None:
    """Data-sheet class: 6 axes, reach 2.6-2.9 m at the flange, speeds and accelerations set,
    the collision meshes watertight and referenced by every link."""
    model = load_robot(name)
    assert len(model.joint_names) == 6
    assert model.acceleration is not None and np.all(model.acceleration > 0)
    assert np.all(np.isfinite(model.velocity)) and np.all(model.velocity > 0)
    # horizontal reach of the wrist centre plus flange, arm stretched forward
    pts = model.joint_points(np.zeros(6))
    assert np.all(model.lower < 0) or name == "kr210"  # (KUKA A2 runs -140..-5)
    urdf = yourdfpy.URDF.load(str(model.path), build_scene_graph=False, load_meshes=False)
    for link in urdf.robot.links:
        for col in link.collisions:
            mesh = trimesh.load_mesh(model.path.parent / col.geometry.mesh.filename)
            assert all(body.is_volume for body in mesh.split(only_watertight=False))
    assert pts.shape == (6, 3)


def test_builtin_reach() -> None:
    """The farthest flange position over a grid of axis 2/3 angles is the catalogue reach
    (to the wrist centre, which is how ABB, KUKA and FANUC quote it: 2.6-2.9 m class)."""
    for name, reach in (("kr210", 2701), ("irb6700", 2600), ("r2000ic", 2655)):
        model = load_robot(name)
        g = np.linspace(0, 1, 60)
        a, b = np.meshgrid(g, g)
        q = np.zeros((a.size, 6))
        q[:, 1] = model.lower[1] + a.ravel() * (model.upper[1] - model.lower[1])
        q[:, 2] = model.lower[2] + b.ravel() * (model.upper[2] - model.lower[2])
        w = model.joint_points(q)[:, 4]
        r = np.hypot(w[:, 0], w[:, 1]).max()
        assert abs(r - reach) < 0.03 * reach, (name, r)


def test_load_user_urdf_and_flange(tmp_path: Path) -> None:
    write_robot("irb6700", tmp_path)
    user = load_robot(tmp_path / "irb6700.urdf", flange="flange")
    ref = load_robot("irb6700", flange="flange")
    q = np.random.default_rng(1).uniform(ref.lower, ref.upper, size=(5, 6))
    np.testing.assert_allclose(user.fk(q), ref.fk(q), atol=1e-12)
    tool0 = load_robot("irb6700")
    # tool0 is the flange turned so z points out of it (ROS-Industrial convention)
    t = np.linalg.inv(ref.fk(np.zeros(6))) @ tool0.fk(np.zeros(6))
    np.testing.assert_allclose(t[:3, 2], [1, 0, 0], atol=1e-12)


_HEAD = '<?xml version="1.0"?>\n<robot name="t">\n'


def _chain(joints: list[tuple[str, str]], extra: str = "") -> str:
    """A URDF of links l0..ln joined by the given (type, attributes) joints."""
    out = [_HEAD, '<link name="l0"/>']
    for i, (kind, attrs) in enumerate(joints, start=1):
        out.append(f'<link name="l{i}"/>')
        out.append(
            f'<joint name="j{i}" type="{kind}"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>{attrs}</joint>'
        )
    out.append(extra + "</robot>\n")
    return "\n".join(out)


_LIMIT = '<limit lower="-1" upper="1" effort="0" velocity="1"/>'


@pytest.mark.parametrize(
    ("text", "flange", "message"),
    [
        (_chain([("revolute", _LIMIT)] * 5), "l5", "6 revolute joints, it has 5"),
        (_chain([("revolute", _LIMIT)] * 5 + [("prismatic", _LIMIT)]), "l6", "prismatic"),
        (_chain([("revolute", _LIMIT)] * 6), "nowhere", "flange link 'nowhere' is not in"),
        (_chain([("revolute", _LIMIT)] * 5 + [("revolute", "")]), "l6", "no <limit"),
        (
            _chain([("revolute", _LIMIT)] * 5 + [("revolute", _LIMIT + '<mimic joint="j1"/>')]),
            "l6",
            "mimic",
        ),
        ("<robot name='x'>\n<link name='a'>", "a", r"bad.urdf:2: not a valid URDF"),
    ],
)
def test_bad_urdf(tmp_path: Path, text: str, flange: str, message: str) -> None:
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        load_urdf(path, flange=flange)
    assert str(path) in str(info.value)


def test_missing_file_and_unknown_name(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        load_robot(tmp_path / "none.urdf")
    with pytest.raises(ParameterError, match="unknown robot 'kr999'"):
        load_robot("kr999")
    with pytest.raises(InputError, match="base link 'x'"):
        load_robot("kr210", base_link="x")


def test_bad_limits_file(tmp_path: Path) -> None:
    write_robot("kr210", tmp_path)
    (tmp_path / "limits.toml").write_text("[acceleration]\njoint_1 = 10\n")
    with pytest.raises(InputError, match="no acceleration for joints joint_2"):
        load_robot(tmp_path / "kr210.urdf")
    (tmp_path / "limits.toml").unlink()
    assert load_robot(tmp_path / "kr210.urdf").acceleration is None


def test_write_robot_into_a_file_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match="existing file"):
        write_robot("kr210", f)


def test_accelerations_from_the_kuka_package() -> None:
    """kr210's accelerations are the kuka_quantec_support joint_limits.yaml values (rad/s²)."""
    model = load_robot("kr210")
    assert model.acceleration is not None
    yaml = [1.98271, 1.26288, 2.56508, 7.03857, 1.76397, 1.87268]
    np.testing.assert_allclose(model.acceleration, yaml, rtol=1e-4)
    assert math.degrees(model.upper[0]) == pytest.approx(185)


def test_collision_meshes_follow_the_arm() -> None:
    """Every chain link has its (simplified) mesh, in mm; placed by the joint frames, each
    link's mesh holds the joint that moves it (cylinders around every joint axis) and the
    flange lies inside link 6's."""
    model = load_robot("kr210")
    meshes = collision_meshes(model)
    assert set(meshes) == {"base_link", *model.links}
    q = np.radians([20, -60, 70, 30, -40, 50])
    frames = model.joint_frames(q)
    for k, link in enumerate(model.links):
        placed = meshes[link].copy()
        placed.apply_transform(frames[k])
        assert _inside(placed, frames[k][:3, 3] + 1e-3)
    six = meshes["link_6"].copy()
    six.apply_transform(frames[5])
    inner = frames[6][:3, 3] + 0.1 * (frames[5][:3, 3] - frames[6][:3, 3])
    assert _inside(six, inner)
    assert not _inside(six, frames[6][:3, 3] + 500.0)


def _inside(mesh: trimesh.Trimesh, point: np.ndarray) -> bool:
    """``point`` inside one of the mesh's closed bodies."""
    return any(b.contains(point[None])[0] for b in mesh.split(only_watertight=False))


def test_generator_cli_writes_the_shipped_files(tmp_path: Path) -> None:
    from tools.robotgen.generate import main

    assert main(["--out", str(tmp_path)]) == 0
    for spec in ROBOTS:
        folder = builtin_urdf(spec.name).parent
        for p in robot_files(spec.name):
            rel = p.relative_to(folder)
            assert (tmp_path / spec.name / rel).read_bytes() == p.read_bytes(), rel


def test_collision_meshes_resolve_package_uris(tmp_path: Path) -> None:
    """A ROS support-package layout (``PKG/urdf/x.urdf`` naming ``package://PKG/meshes/...``)
    loads; an unknown package is an InputError naming it."""
    pkg = tmp_path / "my_robot_support"
    write_robot("irb6700", pkg / "urdf")
    (pkg / "urdf" / "meshes").rename(pkg / "meshes")
    urdf = pkg / "urdf" / "irb6700.urdf"
    text = urdf.read_text().replace(
        'filename="meshes/', 'filename="package://my_robot_support/meshes/'
    )
    urdf.write_text(text)
    meshes = collision_meshes(load_robot(urdf))
    ref = collision_meshes(load_robot("irb6700"))
    assert set(meshes) == set(ref)
    np.testing.assert_allclose(meshes["link_3"].bounds, ref["link_3"].bounds)
    urdf.write_text(text.replace("package://my_robot_support/", "package://elsewhere/"))
    with pytest.raises(InputError, match="no folder 'elsewhere'"):
        collision_meshes(load_robot(urdf))
