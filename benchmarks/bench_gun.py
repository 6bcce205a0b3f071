"""Gun accessibility benchmark: the 300 welds of the built-in ``biw`` scene, each searched at
36 rotations x 5 axes (untilted + 4 tilted by ``tilt_max``), with each built-in gun.

Prints and writes the "gun" section of BENCHMARKS.md: search time (1 and 2 worker processes),
per-query costs of coal (collision with a security margin, exact distance) next to python-fcl
(distance) where it is installed, and the share of welds each gun reaches and why the others
are not (the gun part that hits, and the mesh it hits).

Run: ``python benchmarks/bench_gun.py [--welds N] [--tilt DEG] [--no-write]``.
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import markdown_table, update_section


def query_costs(scene, positions, normals, params) -> dict[str, float]:
    """Median microseconds per pose of the collision and distance queries (first 20 welds)."""
    from weldpath.environment.gun_access import _poses, candidate_rotations

    out: dict[str, list[float]] = {"collide": [], "distance": []}
    for p, n in zip(positions[:20], normals[:20]):
        poses = _poses(candidate_rotations(n, params).rotations, p)
        t = time.perf_counter()
        scene.collider.collide(scene.structure, poses, params.gun_clearance)
        out["collide"].append((time.perf_counter() - t) / len(poses) * 1e6)
        t = time.perf_counter()
        scene.collider.distance(scene.structure, poses[:12])
        out["distance"].append((time.perf_counter() - t) / 12 * 1e6)
    res = {k: statistics.median(v) for k, v in out.items()}
    try:
        import fcl
    except ImportError:
        return res
    tri = scene.collider.fixed.triangles
    v = tri.reshape(-1, 3)
    f = np.arange(len(v)).reshape(-1, 3)
    wm = fcl.BVHModel()
    wm.beginModel(len(v), len(f))
    wm.addSubModel(v, f)
    wm.endModel()
    g = scene.structure.triangles.reshape(-1, 3)
    gm = fcl.BVHModel()
    gm.beginModel(len(g), len(g) // 3)
    gm.addSubModel(g, np.arange(len(g)).reshape(-1, 3))
    gm.endModel()
    wo, go = fcl.CollisionObject(wm, fcl.Transform()), fcl.CollisionObject(gm, fcl.Transform())
    times = []
    for p, n in zip(positions[:20], normals[:20]):
        poses = _poses(candidate_rotations(n, params).rotations[:12], p)
        t = time.perf_counter()
        for pose in poses:
            go.setTransform(fcl.Transform(pose[:3, :3], pose[:3, 3]))
            fcl.distance(go, wo, fcl.DistanceRequest(), fcl.DistanceResult())
        times.append((time.perf_counter() - t) / len(poses) * 1e6)
    res["fcl distance"] = statistics.median(times)
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--welds", type=int, default=300)
    ap.add_argument("--tilt", type=float, default=10.0, help="tilt_max of the 5-axis search")
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args()

    from weldpath.environment.gun_access import GunAccessParams, gun_access, prepare_gun_scene
    from weldpath.inputs import load_workpiece, read_joints
    from weldpath.inputs.gun import builtin_gun
    from weldpath.scenes import get_scene

    scene_files = get_scene("biw", welds=args.welds)
    work = load_workpiece(scene_files.meshes)
    joints = read_joints(scene_files.joints)
    ids = [j.id for j in joints]
    pos = np.array([j.position for j in joints])
    nor = np.array([j.normal for j in joints])
    names = [s.path.name for s in work.sources]
    rows, share_rows, why_rows, cost_rows = [], [], [], []
    for gun_name in ("c-gun", "x-gun"):
        gun = builtin_gun(gun_name)
        t = time.perf_counter()
        scene = prepare_gun_scene(gun, work.triangles, work.mesh_index, names)
        prep = time.perf_counter() - t
        for tilt, flip in itertools.product((0.0, args.tilt), (False, True)):
            params = GunAccessParams(tilt_max=tilt, flip=flip)
            n_cand = params.rotations * (1 + (params.tilt_directions if tilt > 0 else 0))
            n_cand *= 2 if flip else 1
            times = {}
            result = None
            for workers in (1, 2):
                t, c = time.perf_counter(), time.process_time()
                result = gun_access(scene, ids, pos, nor, params, workers=workers, gun=gun)
                times[workers] = time.perf_counter() - t
                if workers == 1:
                    cpu = time.process_time() - c
            assert result is not None
            reach = [a for a in result if a.reachable]
            rows.append(
                [
                    gun_name,
                    f"{params.rotations} x {n_cand // params.rotations}",
                    f"{tilt:g}",
                    "yes" if flip else "no",
                    f"{prep:.2f}",
                    f"{times[1]:.1f}",
                    f"{cpu:.1f}",
                    f"{times[2]:.1f}",
                    f"{cpu / len(ids) / n_cand * 1e6:.0f}",
                ]
            )
            free = [a.free_degrees for a in reach]
            share_rows.append(
                [
                    gun_name,
                    f"{tilt:g}",
                    "yes" if flip else "no",
                    f"{len(reach)} / {len(ids)}",
                    f"{100 * len(reach) / len(ids):.1f} %",
                    f"{statistics.median(free):.0f}" if free else "-",
                    f"{statistics.median([a.margin for a in reach]):.1f}" if reach else "-",
                ]
            )
            if tilt > 0 and flip:
                why = Counter(
                    (a.part, a.obstacle, "touches" if a.best_clearance == 0 else "too close")
                    for a in result
                    if not a.reachable
                )
                sealed = sum(1 for a in result if not a.reachable and a.id.endswith("s"))
                for (part, obst, kind), c in why.most_common(8):
                    why_rows.append([gun_name, part, obst, kind, c])
                why_rows.append(
                    [gun_name, "(of them sealed welds, inside closed sills)", "", "", sealed]
                )
        costs = query_costs(scene, pos, nor, GunAccessParams(tilt_max=args.tilt))
        cost_rows.append(
            [
                gun_name,
                scene.structure.triangles.shape[0],
                f"{costs['collide']:.0f}",
                f"{costs['distance']:.0f}",
                f"{costs.get('fcl distance', float('nan')):.0f}",
            ]
        )
    t1 = markdown_table(
        [
            "gun",
            "rotations x axes",
            "tilt_max",
            "flip",
            "BVHs s",
            "1 worker s",
            "1 worker CPU s",
            "2 workers s",
            "CPU us / candidate",
        ],
        rows,
    )
    t2 = markdown_table(
        [
            "gun",
            "tilt_max",
            "flip",
            "reachable",
            "share",
            "median free rotation deg",
            "median margin mm",
        ],
        share_rows,
    )
    t3 = markdown_table(["gun", "part", "hits mesh", "best pose", "welds"], why_rows)
    t4 = markdown_table(
        [
            "gun",
            "gun triangles (open + closed copies)",
            "coal collide (margin 5) us",
            "coal distance us",
            "python-fcl distance us",
        ],
        cost_rows,
    )
    load = os.getloadavg()[0]
    body = (
        f"Load average when measured: {load:.1f} on {os.cpu_count()} cores (wall times are "
        "inflated by the other jobs; the CPU time of the 1-worker run is what the search "
        "costs).\n\n"
        f"`python benchmarks/bench_gun.py`: the {len(ids)} welds of `biw` (77,408 triangles), "
        "gun_clearance 5 mm, exempt_radius 10 mm, default gun sizes (docs/gun.md). The search "
        "tests each candidate with one coal collision query (security margin = clearance) for "
        "the gun's structure, then the tips against the workpiece round the weld with the exempt "
        "ball cut out; exact distances only for the margins of clear candidates near the "
        "metal and for the best clearance of blocked welds. `flip`: the axis round `+normal` "
        "searched too (the default; the gun closing from the other side of the sheets, "
        "docs/gun.md), twice the candidates.\n\n"
        f"{t1}\n\n{t2}\n\nWhy the other welds are not reachable (5-axis search with flip; "
        "the part at the best pose found, or the part most often in contact where every pose "
        "touches):\n\n"
        f"{t3}\n\nQuery costs (median per pose, first 20 welds):\n\n{t4}\n"
    )
    print(body)
    if not args.no_write:
        update_section("gun", "Gun accessibility (`python benchmarks/bench_gun.py`)", body)


if __name__ == "__main__":
    main()
