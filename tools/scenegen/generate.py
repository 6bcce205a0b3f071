"""Deterministic generator of the built-in scenes' package data.

``python -m tools.scenegen [--out DIR] [--pictures DIR] [--report]``, run from the repository
root, rebuilds ``src/weldpath/scenes/data/<scene>/`` (STL meshes and ``joints.csv``) byte for
byte: no randomness is involved, so the shipped files must equal a fresh run (the tests check
this).
"""

from __future__ import annotations

import argparse
import itertools
import logging
from pathlib import Path

import numpy as np
import trimesh

from tools.scenegen import checks
from tools.scenegen.fixture import build_fixture
from tools.scenegen.part import PartDesign, build_part
from weldpath.outputs.atomic import atomic_write_bytes
from weldpath.scenes.geometry import concatenate, stl_bytes
from weldpath.scenes.table1 import PAPER_SEQUENCE, TABLE1, joint_array

logger = logging.getLogger(__name__)

#: the package data in the source tree (not an installed copy)
DATA_DIR = Path(__file__).resolve().parents[2] / "src" / "weldpath" / "scenes" / "data"
CLEARANCE = 5.0  # mm, the paper's obstacle distance


def joint_normals(mesh: trimesh.Trimesh, design: PartDesign) -> np.ndarray:
    """Unit torch-side normals (15, 3): mean normal of the triangles each joint lies on."""
    positions = joint_array()
    normals = np.empty_like(positions)
    triangles = mesh.triangles
    for k, joint_id in enumerate(TABLE1):
        gaps = np.sqrt(checks.squared_distances(positions[k : k + 1], triangles)[0])
        touching = gaps < 1e-6
        if not touching.any():
            raise RuntimeError(f"joint {joint_id} is not on the part surface")
        normal = (mesh.face_normals[touching] * mesh.area_faces[touching, None]).sum(0)
        normal = normal if normal @ design.torch_normal(joint_id) > 0 else -normal
        normals[k] = normal / np.linalg.norm(normal)
    return normals


def joints_csv(normals: np.ndarray) -> str:
    """``joints.csv`` text: header ``id,x,y,z,nx,ny,nz`` and six decimals."""
    lines = ["id,x,y,z,nx,ny,nz"]
    for joint_id, normal in zip(TABLE1, normals):
        values = (*TABLE1[joint_id], *normal)
        lines.append(",".join([joint_id, *(f"{v:.6f}" for v in values)]))
    return "\n".join(lines) + "\n"


def build_files() -> dict[str, dict[str, bytes]]:
    """Every scene's files as bytes: ``{scene: {file name: content}}``."""
    design = PartDesign.from_table1()
    part = build_part(design)
    clamps = build_fixture(design)
    part_stl = stl_bytes(part)
    joints = joints_csv(joint_normals(part, design)).encode("utf-8")
    return {
        "paper": {"part.stl": part_stl, "joints.csv": joints},
        "fixture": {
            "part.stl": part_stl,
            "clamps.stl": stl_bytes(clamps),
            "joints.csv": joints,
        },
    }


def write_files(out_dir: Path) -> list[Path]:
    """Write all scenes under ``out_dir/<scene>/`` atomically; return the written paths."""
    written = []
    for scene, files in build_files().items():
        for name, content in files.items():
            written.append(atomic_write_bytes(Path(out_dir) / scene / name, content))
            logger.info("wrote %s (%d bytes)", written[-1], len(content))
    return written


def report(meshes: list[trimesh.Trimesh], normals: np.ndarray) -> dict[str, object]:
    """Constraint measurements of one scene (straight segments between virtual joints)."""
    mesh = concatenate(meshes)
    positions = joint_array()
    virtual = checks.virtual_joints(mesh, positions, normals, CLEARANCE)
    ids = list(TABLE1)
    order = [ids.index(j) for j in PAPER_SEQUENCE]
    legs = checks.blocked_pairs(mesh, virtual, itertools.pairwise(order), CLEARANCE)
    pairs = checks.blocked_pairs(mesh, virtual, itertools.combinations(range(15), 2), CLEARANCE)

    def detour(i: int, j: int) -> float:
        straight = float(np.linalg.norm(virtual[j] - virtual[i]))
        way = checks.one_waypoint_detour(mesh, virtual[i], virtual[j], CLEARANCE, radius=40.0)
        return round(way - straight, 2)

    return {
        "triangles": len(mesh.faces),
        "blocked_sequence_legs": {
            f"{ids[i]}-{ids[j]}": {"clearance": round(g, 2), "one_waypoint_extra": detour(i, j)}
            for (i, j), g in legs.items()
        },
        "clearance_3_7": round(checks.segment_clearance(mesh, virtual[2], virtual[6]), 2),
        "blocked_length_3_7": round(checks.blocked_length(mesh, virtual[2], virtual[6]), 1),
        "one_waypoint_extra_3_7": detour(2, 6),
        "blocked_pairs": len(pairs),
        "virtual_joint_offsets": np.round(np.linalg.norm(virtual - positions, axis=1), 2).tolist(),
    }


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point: regenerate the data, optionally pictures and a report."""
    parser = argparse.ArgumentParser(prog="python -m tools.scenegen", description=__doc__)
    parser.add_argument(
        "--out", type=Path, default=DATA_DIR, help="output folder (default: package data)"
    )
    parser.add_argument(
        "--pictures", type=Path, help="also draw scenes-<name>.png into this folder (biw included)"
    )
    parser.add_argument("--report", action="store_true", help="print the constraint measurements")
    args = parser.parse_args(argv)
    for path in write_files(args.out):
        print(path)  # noqa: T201
    if args.pictures or args.report:
        design = PartDesign.from_table1()
        part, clamps = build_part(design), build_fixture(design)
        normals = joint_normals(part, design)
        scenes = {"paper": [part], "fixture": [part, clamps]}
        if args.report:
            for name, meshes in scenes.items():
                print(name, report(meshes, normals))  # noqa: T201
        if args.pictures:
            from weldpath.plotting.scene_plot import render_scene

            joints = {k: np.array(v) for k, v in TABLE1.items()}
            colours = ["#b9c3cc", "#d08a3c"]
            for name, meshes in scenes.items():
                path = args.pictures / f"scenes-{name}.png"
                render_scene(path, list(zip(meshes, colours)), joints, f"weldpath scene '{name}'")
                print(path)  # noqa: T201
            from weldpath.plotting.scene_plot import render_biw

            print(render_biw(args.pictures / "scenes-biw.png"))  # noqa: T201
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
