"""Grid-model benchmark: build time and peak memory of the environment.

Cases: the built-in paper and fixture scenes, a synthetic sheet of >= 200,000 triangles over
>= 20 million cells, and a car-body-sized closed shell (4.5 m x 1.8 m x 1.5 m, about 100
million 5 mm cells). Each case runs in a fresh process so its peak RSS is its own; the build
is timed warm (median of repeats after a first call that also compiles/loads the Numba cache).

Run: ``python benchmarks/bench_grid.py [--quick]``; writes the "grid" section of BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import markdown_table, update_section


def sheet_triangles(nu: int = 320, nv: int = 320) -> tuple:
    """A wavy 2.0 m x 1.2 m sheet (2 * nu * nv triangles) bent into a 1 m tall dome."""
    import numpy as np

    u, v = np.meshgrid(np.linspace(0, 2000, nu + 1), np.linspace(0, 1200, nv + 1), indexing="ij")
    z = 1000 * np.sin(np.pi * u / 2000) * np.sin(np.pi * v / 1200) + 25 * np.sin(u / 40) * np.cos(
        v / 55
    )
    pts = np.stack([u, v, z], axis=-1)
    a, b = pts[:-1, :-1], pts[1:, :-1]
    c, d = pts[1:, 1:], pts[:-1, 1:]
    tri = np.concatenate(
        [np.stack([a, b, c], -2).reshape(-1, 3, 3), np.stack([a, c, d], -2).reshape(-1, 3, 3)]
    )
    joints = pts[nu // 4 :: nu // 4, nv // 4 :: nv // 4].reshape(-1, 3)[:2]
    return tri, joints


def shell_triangles() -> tuple:
    """A closed ellipsoid shell the size of a car body: 4.5 x 1.8 x 1.5 m, 327,680 triangles."""
    import numpy as np
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=7)
    tri = sphere.triangles * np.array([2250.0, 900.0, 750.0])
    joints = np.array([[0.0, 0.0, 750.0], [0.0, 900.0, 0.0]])
    return tri, joints


def run_case(name: str, repeat: int) -> dict:
    import numpy as np

    from weldpath.environment import EnvironmentParams, GridParams, build_environment
    from weldpath.inputs import Joint, Workpiece, load_workpiece, read_joints

    if name in ("paper", "fixture"):
        from weldpath.scenes import get_scene

        scene = get_scene(name)
        work, joints = load_workpiece(list(scene.meshes)), read_joints(scene.joints)
    else:
        tri, jpos = sheet_triangles() if name == "sheet" else shell_triangles()
        work = Workpiece.from_triangles(tri, name)
        joints = [Joint(str(i), p) for i, p in enumerate(jpos)]
    params = EnvironmentParams(grid=GridParams(max_memory_bytes=8 * 2**30))
    t0 = time.perf_counter()
    env = build_environment(work, joints, params)
    first = time.perf_counter() - t0
    grid_times, env_times = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        env = build_environment(work, joints, params)
        env_times.append(time.perf_counter() - t0)
        grid_times.append(env.grid.build_time_s)
    g = env.grid
    return {
        "case": name,
        "triangles": work.n_triangles,
        "shape": "x".join(map(str, g.shape)),
        "cells": g.n_cells,
        "obstacle": g.obstacle_cells,
        "sealed": g.sealed_cells,
        "first_s": first,
        "grid_s": float(np.median(grid_times)),
        "env_s": float(np.median(env_times)),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--case", help=argparse.SUPPRESS)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="skip the car-body shell")
    args = ap.parse_args()
    if args.case:
        print(json.dumps(run_case(args.case, args.repeat)))
        return
    cases = ["paper", "fixture", "sheet"] + ([] if args.quick else ["shell"])
    rows = []
    for case in cases:
        rep = args.repeat if case in ("paper", "fixture") else 2
        out = subprocess.run(
            [sys.executable, __file__, "--case", case, "--repeat", str(rep)],
            capture_output=True,
            text=True,
            check=True,
        )
        r = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(r)
        print(
            f"{case:8s} {r['triangles']:>8,} tris {r['cells']:>12,} cells  grid "
            f"{r['grid_s']:.3f} s  env {r['env_s']:.3f} s  peak {r['peak_rss_mb']:.0f} MB"
        )
    table = markdown_table(
        [
            "case",
            "triangles",
            "grid shape",
            "cells",
            "obstacle cells",
            "sealed cells",
            "grid build (median, warm)",
            "environment (grid + checker + virtual joints)",
            "first call (incl. cache load)",
            "peak RSS of the process",
        ],
        [
            [
                r["case"],
                f"{r['triangles']:,}",
                r["shape"],
                f"{r['cells']:,}",
                f"{r['obstacle']:,}",
                f"{r['sealed']:,}",
                f"{r['grid_s']:.3f} s",
                f"{r['env_s']:.3f} s",
                f"{r['first_s']:.2f} s",
                f"{r['peak_rss_mb']:.0f} MB",
            ]
            for r in rows
        ],
    )
    body = (
        "Goals (issue 2): paper scene < 0.1 s warm; >= 200k triangles over >= 20 M cells in "
        "< 30 s and < 2 GB peak on 2 cores. `sheet` is a 204,800-triangle wavy 2 m x 1.2 m "
        "dome; `shell` a closed 327,680-triangle ellipsoid the size of a car body (its "
        "interior is sealed by the flood fill). Peak RSS includes the Python interpreter, "
        "NumPy and Numba (about 150-200 MB before any grid).\n\n" + table
    )
    update_section("grid", "Grid model (`python benchmarks/bench_grid.py`)", body)


if __name__ == "__main__":
    main()
