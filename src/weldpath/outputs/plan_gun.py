"""The plan file's gun fields (docs/plan-format.md, ``gun`` and ``legs[k].tcp_poses``).

``gun`` names the gun's files beside the plan (``gun.stl`` in mm, ``gun.toml`` with the TCP,
opening and parts) with their sha256, the TCP frame in the mesh's own coordinates, the rule
the plan was made with, and per welded joint the gun's orientation, free rotation intervals
and pre-position. :func:`write_gun_files` writes the two files when the plan is written.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from weldpath.errors import PlanFileError
from weldpath.model.plan import FileRef, GunRecord, GunWeld, Leg, Plan
from weldpath.outputs.atomic import atomic_write_bytes
from weldpath.outputs.fields import absolute_path as _abs
from weldpath.outputs.fields import number as _num
from weldpath.outputs.fields import relative_path as _rel
from weldpath.outputs.fields import vec as _vec
from weldpath.outputs.fields import vector as _vector


def gun_to_dict(g: GunRecord, base_dir: str | os.PathLike[str] | None) -> dict[str, Any]:
    """The ``gun`` object of the plan file."""
    return {
        "name": g.name,
        "mesh": {"file": _rel(g.mesh.path, base_dir), "sha256": g.mesh.sha256},
        "toml": {"file": _rel(g.toml.path, base_dir), "sha256": g.toml.sha256},
        "tcp": {"position": _vec(g.tcp[:3]), "quaternion": _vec(g.tcp[3:])},
        "opening": g.opening,
        "clearance": g.clearance,
        "tilt_max": g.tilt_max,
        "approach": g.approach,
        "exempt_radius": g.exempt_radius,
        "rotations": g.rotations,
        "tilt_rings": g.tilt_rings,
        "tilt_directions": g.tilt_directions,
        "unproven_legs": list(g.unproven_legs),
        "flip": g.flip,
        "reroutes": g.reroutes,
        "avoided_pairs": [[a, b] for a, b in g.avoided],
        "welds": [
            {
                "id": w.id,
                "rotation": w.rotation,
                "tilt": w.tilt,
                "tilt_direction": w.tilt_direction,
                "margin": w.margin if math.isfinite(w.margin) else None,
                "free_intervals": [[float(a), float(b)] for a, b in w.free_intervals],
                "free_degrees": w.free_degrees,
                "pre_pose": _vec(w.pre_pose),
                "approach_direction": _vec(w.approach_direction),
                "flipped": w.flipped,
            }
            for w in g.welds
        ],
    }


def write_gun_files(g: GunRecord, folder: Path) -> None:
    """Write ``gun.stl`` and ``gun.toml`` of the plan's gun into ``folder`` (atomically):
    from the gun in memory, else copied from the files the plan was read with."""
    if g.gun is not None:
        from weldpath.inputs.gun.files import gun_files

        for name, data in gun_files(g.gun).items():
            atomic_write_bytes(folder / name, data)
        return
    for ref, name in ((g.mesh, "gun.stl"), (g.toml, "gun.toml")):
        src = Path(ref.path)
        if src.is_file() and src.resolve() != (folder / name).resolve():
            atomic_write_bytes(folder / name, src.read_bytes())


def _ref(d: Any, where: str, base_dir: str | os.PathLike[str] | None) -> FileRef:
    if not isinstance(d, dict):
        raise PlanFileError(f"{where}: expected an object with file and sha256")
    f, h = d.get("file"), d.get("sha256")
    if not isinstance(f, str) or not isinstance(h, str):
        raise PlanFileError(f"{where}: expected file and sha256 strings")
    return FileRef(_abs(f, base_dir), h)


def gun_from_dict(d: Any, base_dir: str | os.PathLike[str] | None) -> GunRecord | None:
    """The plan's :class:`GunRecord` (``None`` when the plan has no gun)."""
    if d is None:
        return None
    if not isinstance(d, dict):
        raise PlanFileError("gun: expected an object or null")
    tcp = d.get("tcp")
    if not isinstance(tcp, dict):
        raise PlanFileError("gun.tcp: expected {position, quaternion}")
    welds = []
    raw = d.get("welds", [])
    if not isinstance(raw, list):
        raise PlanFileError("gun.welds: expected a list")
    for k, w in enumerate(raw):
        where = f"gun.welds[{k}]"
        if not isinstance(w, dict) or not isinstance(w.get("id"), str):
            raise PlanFileError(f"{where}: expected an object with an id")
        intervals = w.get("free_intervals", [])
        if not isinstance(intervals, list):
            raise PlanFileError(f"{where}.free_intervals: expected a list")
        margin = w.get("margin")
        welds.append(
            GunWeld(
                w["id"],
                _num(w.get("rotation"), f"{where}.rotation", -720, 720),
                _num(w.get("tilt"), f"{where}.tilt", 0, 90),
                _num(w.get("tilt_direction"), f"{where}.tilt_direction", -720, 720),
                math.nan if margin is None else _num(margin, f"{where}.margin"),
                tuple(
                    (float(a), float(b))
                    for a, b in (
                        _vector(iv, 2, f"{where}.free_intervals[{i}]")
                        for i, iv in enumerate(intervals)
                    )
                ),
                _num(w.get("free_degrees"), f"{where}.free_degrees", 0, 360),
                _vector(w.get("pre_pose"), 7, f"{where}.pre_pose"),
                _vector(w.get("approach_direction"), 3, f"{where}.approach_direction"),
                _flag(w.get("flipped", False), f"{where}.flipped"),
            )
        )
    unproven = d.get("unproven_legs", [])
    if not isinstance(unproven, list) or not all(
        isinstance(i, int) and not isinstance(i, bool) and i >= 0 for i in unproven
    ):
        raise PlanFileError("gun.unproven_legs: expected a list of leg indices")
    avoided = d.get("avoided_pairs", [])
    if not isinstance(avoided, list) or not all(
        isinstance(pair, list) and len(pair) == 2 and all(isinstance(x, str) for x in pair)
        for pair in avoided
    ):
        raise PlanFileError("gun.avoided_pairs: expected a list of [id, id] pairs")

    def count(key: str, lo: int, hi: int) -> int:
        v = d.get(key)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise PlanFileError(f"gun.{key}: expected an integer in {lo}..{hi}, got {v!r}")
        return v

    name = d.get("name")
    if not isinstance(name, str):
        raise PlanFileError("gun.name: expected a string")
    return GunRecord(
        name=name,
        mesh=_ref(d.get("mesh"), "gun.mesh", base_dir),
        toml=_ref(d.get("toml"), "gun.toml", base_dir),
        tcp=np.concatenate(
            [
                _vector(tcp.get("position"), 3, "gun.tcp.position"),
                _vector(tcp.get("quaternion"), 4, "gun.tcp.quaternion"),
            ]
        ),
        opening=_num(d.get("opening"), "gun.opening", 0, 1000),
        clearance=_num(d.get("clearance"), "gun.clearance", 0, 1000),
        tilt_max=_num(d.get("tilt_max"), "gun.tilt_max", 0, 45),
        approach=_num(d.get("approach"), "gun.approach", 0, 10000),
        exempt_radius=_num(d.get("exempt_radius"), "gun.exempt_radius", 0, 25),
        rotations=count("rotations", 1, 3600),
        tilt_rings=count("tilt_rings", 1, 20),
        tilt_directions=count("tilt_directions", 1, 72),
        welds=tuple(welds),
        unproven_legs=tuple(unproven),
        reroutes=count("reroutes", 0, 1000) if "reroutes" in d else 0,
        avoided=tuple((a, b) for a, b in avoided),
        flip=_flag(d.get("flip", False), "gun.flip"),
    )


def _flag(v: Any, where: str) -> bool:
    if not isinstance(v, bool):
        raise PlanFileError(f"{where}: expected true or false, got {v!r}")
    return v


def add_tcp_poses(out: dict[str, Any], plan: Plan) -> None:
    """``legs[k].tcp_poses`` for the legs that have them."""
    for leg, d in zip(plan.legs, out["legs"]):
        if leg.tcp_poses is not None:
            d["tcp_poses"] = np.asarray(leg.tcp_poses, dtype=np.float64).tolist()


def read_tcp_poses(data: dict[str, Any], legs: list[Leg]) -> list[Leg]:
    import dataclasses

    raw = data.get("legs", [])
    out = []
    for k, (leg, d) in enumerate(zip(legs, raw)):
        rows = d.get("tcp_poses") if isinstance(d, dict) else None
        if rows is None:
            out.append(leg)
            continue
        if not isinstance(rows, list) or len(rows) < 2:
            raise PlanFileError(f"legs[{k}].tcp_poses: expected at least two poses")
        arr = np.array([_vector(r, 7, f"legs[{k}].tcp_poses[{i}]") for i, r in enumerate(rows)])
        out.append(dataclasses.replace(leg, tcp_poses=arr))
    return out
