"""Read a :class:`~weldpath.inputs.robot.model.RobotModel` from a URDF file (with yourdfpy).

Only the serial chain from the base link to the named flange is used: it must hold exactly six
movable joints, all revolute (or continuous), none a mimic joint. Fixed joints in between are
folded into the next joint's origin.
"""

from __future__ import annotations

import logging
import math
import tomllib
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np

from weldpath.errors import InputError, MissingDependencyError
from weldpath.inputs.robot.model import N_AXES, RobotModel

log = logging.getLogger(__name__)

#: File beside the URDF with axis accelerations (``[acceleration] joint = deg/s²``) and the
#: joint-space home (``[home] joint = deg``, optional).
LIMITS_FILE = "limits.toml"
#: Default flange link: ROS-Industrial's tool flange, z out of the flange.
DEFAULT_FLANGE = "tool0"
_MM = 1000.0


def _yourdfpy() -> Any:
    try:
        import yourdfpy
    except ImportError:  # pragma: no cover - a core dependency
        raise MissingDependencyError(
            "reading a URDF needs the yourdfpy package: pip install 'yourdfpy>=0.0.56'"
        ) from None
    return yourdfpy


def load_urdf(
    path: str | Path,
    flange: str = DEFAULT_FLANGE,
    base_link: str | None = None,
    name: str | None = None,
) -> RobotModel:
    """The chain ``base_link`` -> ``flange`` of the URDF at ``path``.

    ``base_link``: ``None`` takes the URDF's root link. ``name``: the model's name (default
    the URDF's ``<robot name>``). Raises :class:`InputError` naming the file for a missing or
    unreadable file, an unknown link, or a chain that is not six revolute joints.
    """
    p = Path(path)
    where = str(p)
    if not p.is_file():
        raise InputError("robot URDF file not found", path=where)
    try:  # yourdfpy quietly "repairs" broken XML; refuse it, with the line
        ElementTree.parse(p)
    except ElementTree.ParseError as exc:
        raise InputError(
            f"not a valid URDF (XML): {exc}", path=where, line=exc.position[0]
        ) from None
    except OSError as exc:
        raise InputError(f"cannot read the URDF: {exc.strerror or exc}", path=where) from None
    yourdfpy = _yourdfpy()
    try:
        urdf = yourdfpy.URDF.load(
            str(p), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
        )
    except Exception as exc:  # lxml syntax errors, missing attributes, ...
        raise InputError(f"cannot read the URDF: {exc}", path=where) from None
    robot = urdf.robot
    links = {link.name for link in robot.links}
    by_child = {j.child: j for j in robot.joints}
    if flange not in links:
        raise InputError(
            f"flange link {flange!r} is not in the URDF (links: {', '.join(sorted(links))})",
            path=where,
        )
    if base_link is None:
        roots = sorted(link for link in links if link not in by_child)
        if len(roots) != 1:
            raise InputError(f"the URDF has {len(roots)} root links: {roots}", path=where)
        base_link = roots[0]
    elif base_link not in links:
        raise InputError(f"base link {base_link!r} is not in the URDF", path=where)
    chain = []
    link = flange
    while link != base_link:
        joint = by_child.get(link)
        if joint is None:
            raise InputError(
                f"flange link {flange!r} does not hang below base link {base_link!r}", path=where
            )
        chain.append(joint)
        link = joint.parent
    chain.reverse()
    movable = [j for j in chain if j.type != "fixed"]
    bad = [f"{j.name} ({j.type})" for j in movable if j.type not in ("revolute", "continuous")]
    if bad or len(movable) != N_AXES:
        detail = f"; not revolute: {', '.join(bad)}" if bad else ""
        raise InputError(
            f"the chain {base_link} -> {flange} must have 6 revolute joints, it has "
            f"{len(movable)} movable joints{detail}",
            path=where,
        )
    mimic = [j.name for j in movable if j.mimic is not None]
    if mimic:
        raise InputError(f"mimic joints in the arm chain: {', '.join(mimic)}", path=where)

    origins, axes, lower, upper, velocity, names, moved = [], [], [], [], [], [], []
    pending = np.eye(4)
    for j in chain:
        t = _origin(j.origin)
        if j.type == "fixed":
            pending = pending @ t
            continue
        origins.append(pending @ t)
        pending = np.eye(4)
        axis = np.array(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=np.float64)
        norm = float(np.linalg.norm(axis))
        if not norm > 1e-12:
            raise InputError(f"joint {j.name} has a zero axis", path=where)
        axes.append(axis / norm)
        lo, hi, vel = _limits(j, where)
        lower.append(lo)
        upper.append(hi)
        velocity.append(vel)
        names.append(j.name)
        moved.append(j.child)
    accel = _accelerations(p.parent / LIMITS_FILE, names)
    jerk = _jerks(p.parent / LIMITS_FILE, names)
    home = _home(p.parent / LIMITS_FILE, names)
    return RobotModel(
        name=name or robot.name or p.stem,
        path=p,
        base_link=base_link,
        flange=flange,
        joint_names=tuple(names),
        links=tuple(moved),
        origins=np.array(origins),
        axes=np.array(axes),
        tip=pending,
        lower=np.array(lower),
        upper=np.array(upper),
        velocity=np.array(velocity),
        acceleration=accel,
        jerk=jerk,
        home=home,
    )


def _origin(origin: np.ndarray | None) -> np.ndarray:
    t = np.eye(4) if origin is None else np.array(origin, dtype=np.float64)
    t[:3, 3] *= _MM
    return t


def _limits(joint: Any, where: str) -> tuple[float, float, float]:
    """(lower, upper, velocity) of a joint; a continuous joint gets ±2π, no speed ``inf``."""
    lim = joint.limit
    if joint.type == "continuous":
        lo, hi = -2 * math.pi, 2 * math.pi
    else:
        if lim is None or lim.lower is None or lim.upper is None:
            raise InputError(f"revolute joint {joint.name} has no <limit lower upper>", path=where)
        lo, hi = float(lim.lower), float(lim.upper)
        if not lo < hi:
            raise InputError(
                f"joint {joint.name}: lower limit {lo} is not below upper {hi}", path=where
            )
    vel = float(lim.velocity) if lim is not None and lim.velocity else math.inf
    return lo, hi, vel


def _accelerations(path: Path, names: list[str]) -> np.ndarray | None:
    """Axis accelerations (rad/s²) from ``limits.toml``, or ``None`` without the file."""
    return _axis_table(path, names, "acceleration", "acceleration", "accelerations", "²")


def _jerks(path: Path, names: list[str]) -> np.ndarray | None:
    """Axis jerk limits (rad/s³) from ``limits.toml``'s optional ``[jerk]`` (deg/s³ per
    joint), or ``None`` without the file or the table (the makers' data sheets give none)."""
    return _axis_table(path, names, "jerk", "jerk limit", "jerk limits", "³", optional=True)


def _axis_table(
    path: Path,
    names: list[str],
    key: str,
    one: str,
    many: str,
    power: str,
    optional: bool = False,
) -> np.ndarray | None:
    """A positive value per joint (deg/s^n in the file, rad/s^n returned) from ``limits.toml``'s
    ``[key]``; ``None`` without the file (or, when ``optional``, without the table)."""
    if not path.is_file():
        return None
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"cannot read the axis limits: {exc}", path=str(path)) from None
    table = data.get(key)
    if table is None and optional:
        return None
    if table is None:
        table = {}
    if not isinstance(table, dict):
        raise InputError(f"[{key}] must be a table of joint = deg/s{power}", path=str(path))
    missing = [n for n in names if n not in table]
    if missing:
        raise InputError(f"no {one} for joints {', '.join(missing)}", path=str(path))
    try:
        values = [math.radians(float(table[n])) for n in names]
    except (TypeError, ValueError):
        raise InputError(f"{many} must be numbers (deg/s{power})", path=str(path)) from None
    if not all(v > 0 and math.isfinite(v) for v in values):
        raise InputError(f"{many} must be positive numbers (deg/s{power})", path=str(path))
    return np.array(values)


def _home(path: Path, names: list[str]) -> np.ndarray | None:
    """The joint-space home (rad) from ``limits.toml``'s ``[home]`` (degrees per joint), or
    ``None`` without the file or the table."""
    if not path.is_file():
        return None
    data = tomllib.loads(path.read_text(encoding="utf-8"))  # (read once already: valid)
    table = data.get("home")
    if table is None:
        return None
    missing = [n for n in names if n not in table] if isinstance(table, dict) else names
    if missing:
        raise InputError(f"[home] needs every joint: {', '.join(missing)}", path=str(path))
    try:
        values = [math.radians(float(table[n])) for n in names]
    except (TypeError, ValueError):
        raise InputError("[home] values must be numbers (degrees)", path=str(path)) from None
    if not all(math.isfinite(v) for v in values):
        raise InputError("[home] values must be finite (degrees)", path=str(path))
    return np.array(values)


def collision_meshes(model: RobotModel) -> dict[str, Any]:
    """Each chain link's collision geometry as one ``trimesh.Trimesh`` in the link's own frame,
    mm (the base link and the six moved links; meshes, boxes, cylinders and spheres of the
    URDF's ``<collision>`` elements, their origins applied). Links without collision geometry
    are left out. For arm-collision checks (coal / fcl) on :meth:`RobotModel.joint_frames`."""
    import trimesh

    out: dict[str, Any] = {}
    for name, collisions in _chain_collisions(model):
        parts = []
        for col in collisions:
            g = col.geometry
            if g.mesh is not None:
                file = _mesh_file(g.mesh.filename, model.path)
                try:
                    mesh = trimesh.load_mesh(file, force="mesh")
                except (OSError, ValueError) as exc:
                    raise InputError(
                        f"cannot read collision mesh of link {name}: {exc}", path=str(file)
                    ) from None
                if g.mesh.scale is not None:
                    mesh.apply_scale(g.mesh.scale)
            elif g.box is not None:
                mesh = trimesh.creation.box(extents=g.box.size)
            elif g.cylinder is not None:
                mesh = trimesh.creation.cylinder(radius=g.cylinder.radius, height=g.cylinder.length)
            elif g.sphere is not None:
                mesh = trimesh.creation.icosphere(radius=g.sphere.radius)
            else:
                continue
            mesh.apply_transform(_origin_m(col.origin))
            mesh.apply_scale(_MM)
            parts.append(mesh)
        if parts:
            out[name] = trimesh.util.concatenate(parts)
    return out


def collision_key(model: RobotModel) -> tuple[Any, ...]:
    """What :func:`collision_meshes` reads, as a key: the URDF and every collision mesh file it
    names, each with its size and modification time, and the chain's links. Equal keys give
    the same meshes, so the geometry made of them may be kept (parsing the URDF for its file
    names takes about 2 ms; reading the meshes and cutting them into convex pieces, 60 ms on
    the built-in robots)."""

    def stamp(path: Path) -> tuple[str, int, int]:
        try:
            st = path.stat()
        except OSError:
            return (str(path), -1, -1)  # (collision_meshes says what is wrong with it)
        return (str(path.resolve()), st.st_size, st.st_mtime_ns)

    files = [stamp(Path(model.path))]
    for _, collisions in _chain_collisions(model):
        for col in collisions:
            if col.geometry.mesh is not None:
                files.append(stamp(_mesh_file(col.geometry.mesh.filename, model.path)))
    return (tuple(files), model.base_link, tuple(model.links))


def _chain_collisions(model: RobotModel) -> list[tuple[str, list[Any]]]:
    """The URDF's ``<collision>`` elements of each chain link (base link, then the six), in
    that order: what :func:`collision_meshes` reads and :func:`collision_key` stamps."""
    urdf = _yourdfpy().URDF.load(
        str(model.path), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
    )
    by_name = {link.name: link for link in urdf.robot.links}
    return [(name, list(by_name[name].collisions)) for name in (model.base_link, *model.links)]


def _mesh_file(name: str, urdf: Path) -> Path:
    """The file of a URDF mesh reference: relative to the URDF, ``file://``, or ROS's
    ``package://PKG/...`` resolved against the folder named PKG above the URDF (the usual
    support-package layout ``PKG/urdf/robot.urdf``)."""
    if name.startswith("package://"):
        package, _, rest = name.removeprefix("package://").partition("/")
        for folder in urdf.resolve().parents:
            if folder.name == package:
                return folder / rest
        raise InputError(
            f"mesh {name!r}: no folder {package!r} above the URDF to resolve package:// in",
            path=str(urdf),
        )
    file = Path(name.removeprefix("file://"))
    return file if file.is_absolute() else urdf.parent / file


def _origin_m(origin: np.ndarray | None) -> np.ndarray:
    return np.eye(4) if origin is None else np.array(origin, dtype=np.float64)
