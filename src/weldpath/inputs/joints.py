"""Weld joints from CSV (``id,x,y,z[,nx,ny,nz][,ax,ay,az]``) or JSON.

``ax,ay,az`` (JSON ``approach_x``) is an optional reference direction for the tool's x axis at
that joint (see weldpath.robot.poses).

Ids are kept as strings exactly as written. Every error names the file and, for CSV, the
1-based line number, so a user with 3000 welds can find the bad row.
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from weldpath.errors import InputError, JointError

_REQUIRED = ("id", "x", "y", "z")
_NORMAL = ("nx", "ny", "nz")
_REFERENCE = ("ax", "ay", "az")


@dataclass(frozen=True)
class Joint:
    """One weld joint: its id, position (3,) mm, optional unit normal on the torch side and
    optional unit reference direction for the tool's x axis."""

    id: str
    position: np.ndarray
    normal: np.ndarray | None = None
    reference: np.ndarray | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id, "position": [float(v) for v in self.position]}
        if self.normal is not None:
            out["normal"] = [float(v) for v in self.normal]
        if self.reference is not None:
            out["approach_x"] = [float(v) for v in self.reference]
        return out


def _number(text: Any, what: str, path: str, line: int | None, joint_id: str | None) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise JointError(f"{what} is not a number: {text!r}", joint_id, path, line) from None
    if not math.isfinite(value):
        raise JointError(f"{what} is not finite ({text})", joint_id, path, line)
    return value


def _make_joint(raw: dict[str, Any], path: str, line: int | None) -> Joint:
    jid = raw.get("id")
    if jid is None or str(jid).strip() == "":
        raise JointError("joint has no id", None, path, line)
    jid = str(jid).strip()
    pos = np.array([_number(raw.get(k), f"joint {jid}: {k}", path, line, jid) for k in "xyz"])
    normal = None
    present = [raw.get(k) not in (None, "") for k in _NORMAL]
    if any(present):
        if not all(present):
            raise JointError(f"joint {jid}: give all of nx,ny,nz or none", jid, path, line)
        n = np.array([_number(raw.get(k), f"joint {jid}: {k}", path, line, jid) for k in _NORMAL])
        norm = float(np.linalg.norm(n))
        if norm < 1e-9:
            raise JointError(f"joint {jid}: normal is the zero vector", jid, path, line)
        normal = n / norm
    reference = None
    present = [raw.get(k) not in (None, "") for k in _REFERENCE]
    if any(present):
        if not all(present):
            raise JointError(f"joint {jid}: give all of ax,ay,az or none", jid, path, line)
        r = np.array([_number(raw.get(k), f"joint {jid}: {k}", path, line, jid)
                      for k in _REFERENCE])
        norm = float(np.linalg.norm(r))
        if norm < 1e-9:
            raise JointError(f"joint {jid}: reference direction ax,ay,az is the zero vector",
                             jid, path, line)
        reference = r / norm
    return Joint(jid, pos, normal, reference)


def _read_csv(path: Path) -> list[tuple[Joint, int | None]]:
    with open(path, newline="", encoding="utf-8-sig") as fh:
        rows = list(csv.reader(fh))
    # skip leading blank lines / comments
    start = 0
    while start < len(rows) and (not rows[start] or rows[start][0].lstrip().startswith("#")):
        start += 1
    if start == len(rows):
        raise InputError("joint file is empty", path=str(path))
    header = [h.strip().lower() for h in rows[start]]
    missing = [k for k in _REQUIRED if k not in header]
    if missing:
        raise InputError(
            f"header must contain id,x,y,z (optionally nx,ny,nz); missing {','.join(missing)}",
            path=str(path), line=start + 1,
        )
    out = []
    for i in range(start + 1, len(rows)):
        row, line = rows[i], i + 1
        if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
            continue
        if len(row) != len(header):
            raise InputError(
                f"expected {len(header)} fields ({','.join(header)}), found {len(row)}",
                path=str(path), line=line,
            )
        out.append((_make_joint(dict(zip(header, row)), str(path), line), line))
    return out


def _read_json(path: Path) -> list[tuple[Joint, int | None]]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON: {exc.msg}", path=str(path), line=exc.lineno) from None
    if isinstance(data, dict):
        data = data.get("joints", data)
    if not isinstance(data, list):
        raise InputError('JSON must be a list of joints or {"joints": [...]}', path=str(path))
    out = []
    for k, item in enumerate(data):
        if not isinstance(item, dict):
            raise InputError(f"joint #{k + 1} is not an object", path=str(path))
        raw = dict(item)
        if "position" in raw:
            pos = raw.pop("position")
            if not isinstance(pos, list) or len(pos) != 3:
                raise JointError(f"joint #{k + 1}: position must be [x, y, z]",
                                 str(raw.get("id")), str(path))
            raw.update(zip("xyz", pos))
        if "normal" in raw and raw["normal"] is not None:
            nrm = raw.pop("normal")
            if not isinstance(nrm, list) or len(nrm) != 3:
                raise JointError(f"joint #{k + 1}: normal must be [nx, ny, nz]",
                                 str(raw.get("id")), str(path))
            raw.update(zip(_NORMAL, nrm))
        if "approach_x" in raw and raw["approach_x"] is not None:
            ref = raw.pop("approach_x")
            if not isinstance(ref, list) or len(ref) != 3:
                raise JointError(f"joint #{k + 1}: approach_x must be [ax, ay, az]",
                                 str(raw.get("id")), str(path))
            raw.update(zip(_REFERENCE, ref))
        out.append((_make_joint(raw, str(path), None), None))
    return out


def read_joints(path: str | os.PathLike[str], min_joints: int = 2) -> list[Joint]:
    """Read weld joints from ``path`` (``.csv`` or ``.json``), checking ids and coordinates."""
    p = Path(path)
    if not p.exists():
        raise InputError("joint file not found", path=str(p))
    try:
        entries = _read_json(p) if p.suffix.lower() == ".json" else _read_csv(p)
    except UnicodeDecodeError:
        raise InputError("joint file is not UTF-8 text", path=str(p)) from None
    seen: dict[str, int | None] = {}
    for joint, line in entries:
        if joint.id in seen:
            first = seen[joint.id]
            where = f" (first on line {first})" if first is not None else ""
            raise JointError(f"duplicate joint id {joint.id!r}{where}", joint.id, str(p), line)
        seen[joint.id] = line
    if len(entries) < min_joints:
        raise InputError(f"need at least {min_joints} joints, found {len(entries)}", path=str(p))
    return [j for j, _ in entries]


def joints_array(joints: list[Joint]) -> np.ndarray:
    """(n, 3) float64 positions of ``joints``."""
    return np.array([j.position for j in joints], dtype=np.float64).reshape(-1, 3)
