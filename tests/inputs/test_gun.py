"""Gun models: the built-in guns' geometry, the gun.toml loader (round trip, errors), the CLI."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
from tests.cli.helpers import run_cli, run_cli_subprocess

from weldpath.errors import InputError, ParameterError
from weldpath.inputs.gun import (
    CGunParams,
    builtin_gun,
    get_gun,
    gun_toml,
    load_gun,
    write_gun,
)
from weldpath.inputs.gun.builtin import c_gun


def _mesh(tri: np.ndarray) -> trimesh.Trimesh:
    return trimesh.Trimesh(**trimesh.triangles.to_kwargs(tri))


def _surface_distance(tri: np.ndarray, p: np.ndarray) -> float:
    c = trimesh.triangles.closest_point(tri, np.repeat(p[None], len(tri), 0))
    return float(np.linalg.norm(c - p, axis=1).min())


@pytest.mark.parametrize("name", ["c-gun", "x-gun"])
def test_builtin_gun_geometry(name: str) -> None:
    gun = builtin_gun(name)
    # parts cover the triangles in order, each a closed surface
    assert gun.parts[0].start == 0 and gun.parts[-1].stop == gun.n_triangles
    assert all(a.stop == b.start for a, b in zip(gun.parts, gun.parts[1:]))
    for p in gun.parts:
        assert _mesh(gun.triangles[p.start : p.stop]).is_volume or p.name == "frame"
    tips = {p.name for p in gun.parts if p.tip}
    assert tips == {"fixed_tip", "moving_tip"}
    assert gun.part("moving_tip").moving and not gun.part("fixed_tip").moving
    # the TCP is the fixed tip's face centre; the moving tip faces it `opening` along +z
    fixed = gun.triangles[gun.part("fixed_tip").start : gun.part("fixed_tip").stop]
    moving = gun.triangles[gun.part("moving_tip").start : gun.part("moving_tip").stop]
    assert _surface_distance(fixed, gun.tcp_position) < 1e-6
    assert _surface_distance(moving, gun.moving_tip) < 1e-6
    assert fixed[..., 2].max() == pytest.approx(0.0, abs=1e-6)  # nothing past the tip
    assert moving[..., 2].min() == pytest.approx(gun.opening, abs=1e-5)
    np.testing.assert_allclose(gun.axis, [0, 0, 1])
    # the closed gun: both tips meet at the TCP
    closed = gun.in_tcp_frame(closed=True)
    mt = closed[gun.part("moving_tip").start : gun.part("moving_tip").stop]
    assert mt[..., 2].min() == pytest.approx(0.0, abs=1e-5)


def test_c_gun_throat_is_open_to_its_depth() -> None:
    """Points in the throat (between the arms, from the electrodes back to the throat depth)
    are outside every part but the electrodes."""
    p = CGunParams(throat_depth=300.0)
    gun = c_gun(p)
    body = np.concatenate(
        [
            gun.triangles[q.start : q.stop]
            for q in gun.parts
            if "electrode" not in q.name and "tip" not in q.name and q.name != "rod"
        ]
    )
    xs = np.linspace(p.electrode_diameter, p.throat_depth - 1.0, 25)
    zs = np.linspace(-p.electrode_length + 1.0, p.throat_height - p.electrode_length - 1.0, 9)
    pts = np.array([[x, 0.0, z] for x in xs for z in zs])
    inside = _mesh(body).contains(pts)
    assert not inside.any()
    # and the back is right behind it
    assert _mesh(body).contains(np.array([[p.throat_depth + 1.0, 0.0, 0.0]]))[0]


def test_builtin_params_checked() -> None:
    with pytest.raises(InputError, match=r"unknown key .throat_dept.*did you mean"):
        builtin_gun("c-gun", {"throat_dept": 300}, "<flags>")
    with pytest.raises(ParameterError, match="throat_height"):
        CGunParams(throat_height=100.0)
    with pytest.raises(ParameterError, match="tip_face"):
        builtin_gun("x-gun", {"tip_face": 30.0})
    with pytest.raises(ParameterError, match="unknown gun"):
        builtin_gun("y-gun")


@pytest.mark.parametrize("name", ["c-gun", "x-gun"])
def test_write_and_load_give_the_same_gun(tmp_path: Path, name: str) -> None:
    gun = builtin_gun(name, {"opening": 40.0})
    stl, toml = write_gun(gun, tmp_path / "g")
    assert stl.name == "gun.stl" and toml.name == "gun.toml"
    back = load_gun(toml)
    assert back.same_as(gun)
    assert get_gun(str(toml)).same_as(gun)
    assert get_gun(name).same_as(builtin_gun(name))


def _user_gun(tmp_path: Path, **changes: object) -> Path:
    """The C-gun moved into an arbitrary mesh frame (and scaled by ``scale``), its toml giving
    the TCP in that frame; ``changes`` replace toml lines ``key = value``."""
    gun = c_gun()
    rot = trimesh.transformations.euler_matrix(0.3, -0.7, 1.1)
    rot[:3, 3] = (100.0, -40.0, 250.0)
    scale = float(changes.pop("scale", 1.0))  # type: ignore[arg-type]
    tri = (gun.triangles @ rot[:3, :3].T + rot[:3, 3]) * scale
    folder = tmp_path / "user"
    folder.mkdir(exist_ok=True)
    _mesh(tri).export(folder / "mine.stl")
    text = gun_toml(gun, "mine.stl").replace('name = "c-gun"', 'name = "mine"')
    tcp = rot.copy()
    lines = []
    for line in text.splitlines():
        if line.startswith("position ="):
            line = "position = [" + ", ".join(repr(float(v)) for v in tcp[:3, 3]) + "]"
        elif line.startswith("axis ="):
            line = "axis = [" + ", ".join(repr(float(v)) for v in tcp[:3, 2]) + "]"
        elif line.startswith("quaternion ="):
            continue
        key = line.split(" = ")[0]
        if key in changes:
            line = f"{key} = {changes[key]}" if changes[key] is not None else ""
        lines.append(line)
    seen = {line.split(" = ")[0] for line in text.splitlines()}
    lines[1:1] = [f"{k} = {v}" for k, v in changes.items() if k not in seen]
    x = "x_axis = [" + ", ".join(repr(float(v)) for v in tcp[:3, 0]) + "]"
    lines.insert(
        lines.index("[tcp]  # the fixed electrode's tip; z axis = electrode axis, into the sheet")
        + 1,
        x,
    )
    (folder / "gun.toml").write_text("\n".join(lines) + "\n")
    return folder / "gun.toml"


def test_user_gun_in_its_own_frame(tmp_path: Path) -> None:
    gun = load_gun(_user_gun(tmp_path))
    ref = c_gun()
    assert gun.name == "mine" and gun.parts == ref.parts
    # placed in the TCP frame it is the built-in gun (up to STL's float32 rounding)
    np.testing.assert_allclose(gun.in_tcp_frame(), ref.in_tcp_frame(), atol=1e-3)
    np.testing.assert_allclose(np.linalg.norm(gun.axis), 1.0)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"opening": None}, "missing key 'opening'"),
        ({"position": None}, "missing key 'position' in \\[tcp\\]"),
        ({"axis": "[0.0, 0.0, 0.0]"}, "axis must be a non-zero vector"),
        ({"position": "[0.0, 0.0, 0.0]"}, "position is .* mm off the gun mesh"),
        ({"opening": "80.0"}, "open moving tip .* off the gun mesh"),
        ({"units": '"m"'}, "mm across .* wrong units"),
        ({"scale": 0.001}, "0.\\d+ mm across .* wrong units"),
        ({"colour": '"red"'}, "unknown key 'colour'"),
        ({"moving": '["rod", "arm"]'}, "moving: no \\[\\[part\\]\\] named 'arm'"),
        ({"triangles": "[0, 10]"}, "parts must cover"),
        ({"mesh": '"nope.stl"'}, "no such file"),
        ({"units": '"furlong"'}, "units must be one of"),
        ({"opening": '"wide"'}, "opening must be a number"),
    ],
)
def test_bad_gun_files(tmp_path: Path, changes: dict[str, object], message: str) -> None:
    path = _user_gun(tmp_path, **changes)
    with pytest.raises(InputError, match=message) as err:
        load_gun(path)
    assert str(path) in str(err.value)


def test_axis_and_quaternion_must_agree(tmp_path: Path) -> None:
    path = _user_gun(tmp_path)
    text = path.read_text().replace("[tcp]", "[tcp]\nquaternion = [1.0, 0.0, 0.0, 0.0]", 1)
    path.write_text(text)
    with pytest.raises(InputError, match="axis and the z axis of \\[tcp\\] quaternion differ"):
        load_gun(path)


def test_not_toml(tmp_path: Path) -> None:
    p = tmp_path / "gun.toml"
    p.write_text("mesh = \n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_gun(p)
    with pytest.raises(InputError, match="cannot read"):
        load_gun(tmp_path / "missing.toml")


def test_cli_gun_end_to_end(tmp_path: Path) -> None:
    out, png = tmp_path / "gun", tmp_path / "gun.png"
    r = run_cli_subprocess("gun", "c-gun", "--set", "throat_depth=300", "--out", out, "--png", png)
    assert r.returncode == 0, r.stderr
    assert "wrote" in r.stdout and png.stat().st_size > 10_000
    assert load_gun(out / "gun.toml").same_as(builtin_gun("c-gun", {"throat_depth": 300}))


def test_cli_gun_json_and_errors(tmp_path: Path) -> None:
    import json

    r = run_cli("gun", "x-gun", "--out", tmp_path / "x", "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["name"] == "x-gun" and info["parts"]["moving_tip"] == {
        "triangles": info["parts"]["moving_tip"]["triangles"],
        "moving": True,
        "tip": True,
    }
    assert math.isclose(info["opening"], 60.0)
    for args, message in [
        (["--set", "throat_dept=3"], "unknown key 'throat_dept'"),
        (["--set", "opening=-1"], "opening must be in"),
        (["--set", "opening"], "--set expects KEY=VALUE"),
        (["--png", str(tmp_path / "g.bmpx")], "unknown picture format"),
    ]:
        r = run_cli("gun", "c-gun", "--out", tmp_path / "c", *args)
        assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr
    (tmp_path / "file").write_text("")
    r = run_cli("gun", "c-gun", "--out", tmp_path / "file")
    assert r.returncode == 2 and "existing file" in r.stderr


def test_matrix_of_quaternion_is_scipys_bit_for_bit() -> None:
    """The closed form gives scipy's rotation matrix to the last bit (the plans depend on it),
    normalising any non-zero quaternion."""
    from scipy.spatial.transform import Rotation

    from weldpath.inputs.gun.model import matrix_of_quaternion

    rng = np.random.default_rng(7)
    for _ in range(2000):
        q = rng.normal(size=4) * rng.uniform(0.01, 100.0)
        w, x, y, z = q
        np.testing.assert_array_equal(
            matrix_of_quaternion(q), Rotation.from_quat([x, y, z, w]).as_matrix()
        )
