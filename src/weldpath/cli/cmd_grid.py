"""``weldpath grid``: build the grid model and report (or draw) it."""

from __future__ import annotations

import argparse
from typing import Any

from weldpath.cli.common import add_grid_args, add_input_args, build_env, load_inputs, print_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "grid",
        help="build the 3D grid model and virtual joints (paper section 3)",
        description="Build the voxel grid around the workpiece, label obstacle "
        "cells and snap every joint to its virtual joint.",
    )
    add_input_args(p)
    add_grid_args(p)
    p.add_argument("--json", action="store_true", help="print a JSON object instead of text")
    p.add_argument("--png", metavar="FILE", help="draw mesh, joints and obstacle cells (Fig. 3/4)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from weldpath.cli.common import check_figure_path

    check_figure_path(args.png, "--png")
    inputs = load_inputs(args)
    env = build_env(args, inputs)
    g = env.grid
    info: dict[str, Any] = {
        "cell": g.cell,
        "clearance": g.clearance,
        "rule": g.rule,
        "shape": list(g.shape),
        "origin": [float(v) for v in g.origin],
        "cells": g.n_cells,
        "obstacle_cells": g.obstacle_cells,
        "free_cells": g.free_cells,
        "sealed_cells": g.sealed_cells,
        "near_cells": int(g.stats.get("near_cells", 0)),
        "triangles": env.workpiece.n_triangles if env.workpiece else 0,
        "time_s": g.build_time_s,
        "environment_time_s": env.time_s,
        "virtual_joints": {v.id: [float(c) for c in v.position] for v in env.virtual},
        "virtual_offsets": {v.id: v.offset for v in env.virtual},
        "warnings": list(env.warnings),
    }
    if args.png:
        from weldpath.plotting.grid_plot import save_grid_figure

        save_grid_figure(env, args.png)
        info["png"] = str(args.png)
    if args.json:
        print_json(info)
        return 0
    nx, ny, nz = g.shape
    print(
        f"grid        {nx} x {ny} x {nz} = {g.n_cells:,} cells of {g.cell:g} mm "
        f"(rule {g.rule}, clearance {g.clearance:g} mm)"
    )
    print(f"origin      {', '.join(f'{v:.2f}' for v in g.origin)} mm (centre of cell 0,0,0)")
    print(f"obstacle    {g.obstacle_cells:,} cells")
    print(f"free        {g.free_cells:,} cells ({g.sealed_cells:,} sealed inside solids)")
    print(f"triangles   {info['triangles']:,}")
    print(f"build time  {g.build_time_s:.3f} s (environment {env.time_s:.3f} s)")
    print(
        f"joints      {len(env.virtual)} virtual joints, offsets "
        f"{min(info['virtual_offsets'].values()):.2f}-{max(info['virtual_offsets'].values()):.2f}"
        " mm"
    )
    if args.png:
        print(f"picture     {args.png}")
    return 0
