"""Robot arms: the built-in models (package data) and a user's URDF.

``load_robot("kr210")`` or ``load_robot("my_robot.urdf", flange="tool0")`` gives a
:class:`RobotModel`; :func:`write_robot` copies a built-in robot's files to a folder.
Sources and licences of the built-ins: ``data/README.md``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from weldpath.errors import InputError, ParameterError
from weldpath.inputs.robot.model import N_AXES, RobotModel
from weldpath.inputs.robot.urdf import (
    DEFAULT_FLANGE,
    LIMITS_FILE,
    collision_key,
    collision_meshes,
    load_urdf,
)

__all__ = [
    "BUILTIN_ROBOTS",
    "DEFAULT_FLANGE",
    "LIMITS_FILE",
    "N_AXES",
    "RobotModel",
    "builtin_urdf",
    "collision_key",
    "collision_meshes",
    "load_robot",
    "load_urdf",
    "robot_files",
    "write_robot",
]

#: Built-in robots: name -> description.
BUILTIN_ROBOTS: dict[str, str] = {
    "kr210": "KUKA KR 210 R2700-2: 210 kg, 2,701 mm reach",
    "irb6700": "ABB IRB 6700-200/2.60: 200 kg, 2,600 mm reach",
    "r2000ic": "FANUC R-2000iC/210F: 210 kg, 2,655 mm reach",
}


def _data_dir() -> Path:
    return Path(str(resources.files("weldpath.inputs.robot") / "data"))


def _check_name(name: str) -> None:
    if name not in BUILTIN_ROBOTS:
        raise ParameterError(
            f"unknown robot {name!r}: built-in robots are {', '.join(BUILTIN_ROBOTS)} "
            "(or give a URDF file)"
        )


def builtin_urdf(name: str) -> Path:
    """The packaged URDF of built-in robot ``name``."""
    _check_name(name)
    return _data_dir() / name / f"{name}.urdf"


def robot_files(name: str) -> list[Path]:
    """Every packaged file of built-in robot ``name`` (URDF, ``limits.toml``, meshes)."""
    folder = builtin_urdf(name).parent
    return sorted(p for p in folder.rglob("*") if p.is_file() and not p.name.startswith("."))


def load_robot(
    robot: str | Path, flange: str = DEFAULT_FLANGE, base_link: str | None = None
) -> RobotModel:
    """A built-in robot by name, or a URDF file (``.urdf``) with its flange link named."""
    text = str(robot)
    if text in BUILTIN_ROBOTS:
        return load_urdf(builtin_urdf(text), flange=flange, base_link=base_link, name=text)
    if not (text.lower().endswith(".urdf") or Path(text).is_file()):
        _check_name(text)  # neither a built-in name nor a file: says which names there are
    return load_urdf(text, flange=flange, base_link=base_link)


def write_robot(name: str, out: str | Path) -> list[Path]:
    """Copy built-in robot ``name``'s URDF, ``limits.toml``, meshes and the sources' notice
    into ``out`` (atomically, file by file); returns the written paths. The URDF references
    its meshes relatively (``meshes/<link>.stl``), so the folder is self-contained."""
    from weldpath.outputs.atomic import atomic_write_bytes

    folder = builtin_urdf(name).parent
    dest = Path(out)
    if dest.exists() and not dest.is_dir():
        raise InputError(f"output folder {dest} is an existing file: give a folder")
    sources = [*robot_files(name), _data_dir() / "README.md"]
    written = []
    for src in sources:
        rel = src.relative_to(folder) if src.is_relative_to(folder) else Path(src.name)
        try:
            written.append(atomic_write_bytes(dest / rel, src.read_bytes()))
        except OSError as exc:
            raise InputError(f"cannot write {dest / rel}: {exc.strerror or exc}") from None
    return written
