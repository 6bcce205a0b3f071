"""What ``weldpath plan`` and ``demo`` share: the planning flags, the parameters from flags and
configuration files, running the job, and its summary.

Parameters come from, in increasing precedence: the defaults, ``--config FILE`` (TOML, or a
plan.json whose recorded parameters are reused) and the command-line flags.
"""

from __future__ import annotations

import argparse
import os
import sys
import tomllib
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from weldpath.cli.common import parse_point
from weldpath.errors import InputError
from weldpath.inputs import Workpiece
from weldpath.inputs.ids import terminal
from weldpath.local import PLANNERS
from weldpath.model.plan import Plan
from weldpath.model.summary import PlanSummary
from weldpath.outputs.writer import write_outputs
from weldpath.pipeline.config import PlanParams, config_layer, merge_layers

#: Grid flags whose argparse default is replaced by None, so only flags the user gave override
#: the configuration file (the real defaults live in the params dataclasses and the help text).
_GRID_FLAGS = ("cell", "clearance", "rule", "bounds", "max_memory", "max_snap")


def _sequencer_names() -> list[str]:
    from weldpath.sequencing.registry import SEQUENCERS

    return sorted(SEQUENCERS)


def add_algorithm_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("planning")
    g.add_argument(
        "--local",
        choices=sorted(PLANNERS),
        metavar="NAME",
        help="local planner for the legs: " + ", ".join(sorted(PLANNERS)),
    )
    g.add_argument(
        "--global",
        dest="sequencer",
        choices=_sequencer_names(),
        metavar="NAME",
        help="sequencer for the weld order: " + ", ".join(_sequencer_names()) + " (default auto)",
    )
    g.add_argument("--start", metavar="ID", help="joint id the sequence starts with")
    g.add_argument(
        "--closed",
        action="store_true",
        default=None,
        help="return to the first joint (a closed tour)",
    )
    g.add_argument(
        "--home",
        type=parse_point,
        metavar="X,Y,Z",
        help="robot home position, mm: the route starts and ends there",
    )
    g.add_argument("--seed", type=int, help="random seed (default 0)")
    g.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="any parameter, e.g. local.iterations=20, sequence.particles=100, "
        "legs.neighbours=8 (section optional when the name is unambiguous)",
    )
    g.add_argument(
        "--no-straight-first",
        dest="straight_first",
        action="store_false",
        default=None,
        help="run the local planner even where the straight segment "
        "is clear (reproduces the paper's ACO legs)",
    )
    g.add_argument(
        "--skip-unreachable",
        action="store_true",
        default=None,
        help="plan the other joints when some cannot be reached (no free cell near "
        "them, or no collision-free leg); the plan lists them under 'unreachable'",
    )
    g.add_argument(
        "--approach",
        type=float,
        metavar="D",
        help="approach distance, mm: legs run between approach points D along each "
        "weld's normal, the torch moves straight in and out (default: legs between "
        "virtual joints)",
    )
    g.add_argument(
        "--gun",
        metavar="NAME|gun.toml",
        help="check the whole spot-welding gun at every weld and along every leg: a built-in "
        "gun (c-gun, x-gun; `weldpath gun`) or a gun.toml file (docs/gun.md); default: the "
        "paper's point torch. Welds the gun cannot reach are listed (exit 2) or skipped with "
        "--skip-unreachable",
    )
    g.add_argument(
        "--tilt-max",
        type=float,
        metavar="DEG",
        help="with --gun: half-angle of the tilt cone of the electrode axis round -normal "
        "(default 0, up to about 20)",
    )
    g.add_argument(
        "--robot",
        metavar="NAME|FILE.urdf",
        help="place a robot arm and solve its reach and configuration at every weld: a "
        "built-in robot (kr210, irb6700, r2000ic; `weldpath robot --list`) or a URDF file "
        "(docs/robot-arm.md); welds out of its reach are listed (exit 2) or skipped with "
        "--skip-unreachable. Default: no arm",
    )
    g.add_argument(
        "--robot-base",
        metavar="X,Y,Z,RZ|auto",
        help="with --robot: the robot's base in the part frame, mm and degrees about z "
        "(default 0,0,0,0; weldpath demo: auto), or auto: placed where it reaches the most "
        "welds (docs/robot-arm.md); a negative x needs the = form, --robot-base=-1500,0,0,0",
    )
    g.add_argument(
        "--objective",
        choices=("length", "time"),
        help="what the sequencer minimises: route length (default) or motion time "
        "under the [robot] limits",
    )
    g.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="TOML configuration (or a plan.json to repeat its run)",
    )


def add_output_args(p: argparse.ArgumentParser, default_out: Path) -> None:
    g = p.add_argument_group("output")
    g.add_argument(
        "--out",
        type=Path,
        default=default_out,
        metavar="DIR",
        help="output folder (default %(default)s)",
    )
    g.add_argument("--json", action="store_true", help="print a JSON summary instead of text")
    g.add_argument("--no-cache", action="store_true", help="do not read or write the leg cache")
    g.add_argument("--workers", type=int, metavar="N", help="worker processes for the legs")
    g.add_argument("--no-figures", action="store_true", help="skip plan.png/plan.html")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    for action in p._actions:  # see _GRID_FLAGS
        if action.dest in _GRID_FLAGS:
            if action.help and "%(default)s" in action.help:
                action.help = action.help.replace("%(default)s", str(action.default))
            action.default = None


def params_from_args(args: argparse.Namespace) -> PlanParams:
    """Defaults < --config < flags."""
    base: dict[str, Any] = {}
    if args.config is not None:
        base = config_layer(args.config)
    over: dict[str, dict[str, Any]] = {
        s: {} for s in ("grid", "local", "sequence", "legs", "plan", "gun", "arm")
    }
    for flag, key in (
        ("cell", "cell"),
        ("clearance", "clearance"),
        ("rule", "rule"),
        ("bounds", "bounds"),
        ("max_snap", "max_snap"),
    ):
        if getattr(args, flag, None) is not None:
            over["grid"][key] = getattr(args, flag)
    if getattr(args, "max_memory", None) is not None:
        over["grid"]["max_memory_bytes"] = int(args.max_memory * 2**30)
    if args.local is not None:
        over["local"]["planner"] = args.local
    if args.sequencer is not None:
        over["sequence"]["sequencer"] = args.sequencer
    for key in ("start", "closed", "seed", "skip_unreachable", "approach", "objective"):
        if getattr(args, key) is not None:
            over["plan"][key] = getattr(args, key)
    if args.home is not None:
        over["plan"]["home"] = [float(v) for v in args.home]
    if getattr(args, "gun", None) is not None:
        over["gun"]["name"] = args.gun
    if getattr(args, "tilt_max", None) is not None:
        over["gun"]["tilt_max"] = args.tilt_max
    if getattr(args, "robot", None) is not None:
        over["arm"]["name"] = args.robot
    if getattr(args, "robot_base", None) is not None:
        from weldpath.pipeline.arm import parse_base

        where = parse_base(args.robot_base)
        over["arm"]["base"] = where if isinstance(where, str) else list(where)
    if args.straight_first is not None:
        over["legs"]["straight_first"] = args.straight_first
    if args.no_cache:
        over["legs"]["cache"] = False
    if args.workers is not None:
        over["legs"]["workers"] = args.workers
    data = merge(base, {k: v for k, v in over.items() if v})
    flat: dict[str, Any] = {}
    for item in args.settings:
        key, value = parse_setting(item)
        if "." in key:
            section, name = key.split(".", 1)
            data.setdefault("sequence" if section == "global" else section, {})[name] = value
        else:
            flat[key] = value
    if flat:
        params = PlanParams.from_options(data, **flat)
    else:
        params = PlanParams.from_dict(data, source=str(args.config) if args.config else "<flags>")
    if getattr(args, "robot_base", None) is not None and params.arm.name is None:
        from weldpath.errors import ParameterError

        raise ParameterError("--robot-base places a robot: give --robot NAME|FILE.urdf too")
    return params


def merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """:func:`weldpath.pipeline.config.merge_layers`, with unset (``None``) values left out."""
    out = merge_layers(base, over)
    return {
        k: {kk: vv for kk, vv in v.items() if vv is not None} if isinstance(v, dict) else v
        for k, v in out.items()
    }


def parse_setting(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` with a TOML value (``20``, ``true``, ``"x"``); bare words are strings."""
    if "=" not in text:
        raise InputError(f"--set expects KEY=VALUE, got {text!r}")
    key, raw = (s.strip() for s in text.split("=", 1))
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


@dataclass(frozen=True)
class Outputs:
    """What a run wrote."""

    plan: Plan
    files: dict[str, Path]
    stages: Any = None  #: :class:`weldpath.pipeline.Stages` of the run


def execute(
    args: argparse.Namespace,
    params: PlanParams,
    workpiece: Workpiece | None,
    joints: list,
    out: Path,
    mesh_names: tuple[str, ...] = (),
    final: Path | None = None,
    joints_path: Path | None = None,
    units: str = "mm",
    executor: Executor | None = None,
) -> Outputs:
    """Plan, verify, and write plan.json (+ figures) into ``out``; shared by ``plan`` and
    ``demo``. ``final``: the folder ``out`` will be moved to (paths in the plan are relative
    to it); ``joints_path``: the joint file, recorded with its sha256; ``units``: of the files;
    ``executor``: runs the legs (default: the process pool)."""
    from weldpath.pipeline import run_stages

    progress = not getattr(args, "no_progress", False)
    if workpiece is not None and joints:
        announce_grid(workpiece, joints, params)
        if progress and sys.stderr.isatty():
            announce_compile()
    stages = run_stages(workpiece, joints, params, executor=executor, progress=progress)
    result, files = write_outputs(
        stages.plan,
        workpiece,
        out,
        getattr(args, "no_figures", False),
        mesh_names,
        final,
        joints_path,
        units,
    )
    return Outputs(result, files, stages)


#: Start of the line ``plan`` prints on stderr before building the grid (:func:`announce_grid`).
GRID_LINE = "weldpath: grid "


def announce_grid(workpiece: Workpiece, joints: list, params: PlanParams) -> None:
    """Say on stderr how big the grid will be before building it (a car body is ~100 M
    cells); the build itself refuses a grid over ``--max-memory``."""
    from weldpath.environment.model import grid_plan
    from weldpath.pipeline.run import with_gun_margin

    params = with_gun_margin(params)
    shape, need = grid_plan(workpiece, joints, params.environment, params.home)
    g = params.environment.grid
    cells = shape[0] * shape[1] * shape[2]
    print(
        f"{GRID_LINE}{shape[0]} x {shape[1]} x {shape[2]} = {cells / 1e6:.1f} M cells of "
        f"{g.cell:g} mm, about {need / 2**30:.2f} GiB to build "
        f"(limit {g.max_memory_bytes / 2**30:.2f} GiB)",
        file=sys.stderr,
    )


def announce_compile() -> None:
    """On a terminal: say that this run compiles the kernels first (a cold Numba cache: the
    first run of a source tree or of a wheel built without them), so a silent minute is not
    taken for a hang."""
    from weldpath.environment.labelling import label_cells
    from weldpath.local.grid_kernel import search_kernel
    from weldpath.util.jit import kernels_cached

    if kernels_cached(label_cells, search_kernel) is False:
        print(
            "weldpath: first run: compiling the numerical kernels (a minute or two on 2 "
            "cores; later runs load them from the cache)",
            file=sys.stderr,
        )


def summary(done: Outputs) -> dict[str, Any]:
    """The JSON summary of a run (``--json``): :meth:`PlanSummary.to_dict`, the robot (with
    an arm: :func:`robot_summary`) and the files."""
    robot = robot_summary(done.plan)
    return {
        **PlanSummary.of(done.plan).to_dict(),
        **({"robot": robot} if robot is not None else {}),
        "files": {k: str(v) for k, v in done.files.items()},
    }


def robot_summary(p: Plan) -> dict[str, Any] | None:
    """``{name, base: [x, y, z, rz], home, placement}`` of a plan with a robot (``placement``:
    the search's ``statistics.arm.placement`` with ``--robot-base auto``, else ``None``)."""
    import math

    r = p.robot
    if r is None:
        return None
    x, y, z, qw, _, _, qz = (float(v) for v in r.base)
    rz = math.degrees(2 * math.atan2(qz, qw))
    arm = p.statistics.arm
    return {
        "name": r.name,
        "base": [x, y, z, (rz + 180.0) % 360.0 - 180.0],
        "home": None if r.home is None else [float(v) for v in r.home],
        "placement": None if arm is None or arm.placement is None else arm.placement.to_dict(),
    }


def unreachable_list(p: Plan) -> list[dict[str, str]]:
    """The skipped joints as ``[{"id", "reason"}]`` (the plan file's ``unreachable``)."""
    return [{"id": u.id, "reason": u.reason} for u in p.unreachable]


def print_summary(done: Outputs) -> None:
    s = PlanSummary.of(done.plan)
    print(f"sequence     {terminal(s.route)}")
    if s.unreachable:
        print(f"unreachable  {terminal(s.unreachable_line())}")
    robot = robot_summary(done.plan)
    if robot is not None:
        place = robot["placement"]
        how = (
            f" (placed: reaches {place['served']} of {place['welds']} welds"
            + ("" if place.get("clear") is None else f", {place['clear']} collision-free")
            + f", {place['searched']} bases searched in {place['time_s']:.1f} s)"
            if place
            else ""
        )
        print(
            f"robot        {robot['name']} at base "
            + ",".join(f"{v:.1f}" for v in robot["base"])
            + how
        )
    print(f"total        {s.total_length:.2f} mm{s.bound_text()}")
    if s.gun is not None:
        print(f"gun          {s.gun.line()}")
    o = s.objective
    if o is not None and o.name == "time":
        note = (
            "optimal for these legs"
            if o.optimal
            else (
                f"lower bound {o.lower_bound:.3f} s, gap {100 * o.gap:.2f} %"
                if o.gap is not None
                else "no bound"
            )
        )
        print(f"objective    time: legs {o.total:.3f} s ({note})")
    n = s.legs
    print(
        f"legs         {n.legs}: {n.straight} straight, {n.planned} planned ({s.local}), "
        f"{n.cached} from cache"
    )
    if s.cycle_time is not None:
        c = s.cycle_time
        print(
            f"cycle time   {c.total:.2f} s: legs {c.legs:.2f} s, approach {c.approach:.2f} s, "
            f"weld {c.weld:.2f} s, gun {c.gun:.2f} s"
        )
    print("times        " + ", ".join(f"{k} {v:.2f} s" for k, v in s.times.items()))
    for name, path in done.files.items():
        print(f"{name + ':':<12} {os.path.relpath(path)}")
