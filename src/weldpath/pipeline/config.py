"""All parameters of a planning job in one frozen object, readable from a TOML file.

:class:`PlanParams` nests every stage's parameters: the environment (grid model, virtual
joints), the local planner (name + its own params dataclass), the sequencer (name + params),
the leg-matrix options and the route shape (start, closed, home) with the seed. It converts to
a plain dict (:meth:`PlanParams.to_dict`, recorded in every plan file) and back
(:meth:`PlanParams.from_dict`), so ``weldpath plan --config plan.json`` repeats a run exactly.

TOML layout (every key optional; see docs/configuration.md)::

    [grid]               # GridParams fields + max_snap, far_warning_cells
    cell = 5.0
    [local]              # planner = NAME, then that planner's fields
    planner = "so-aco"
    ants = 50
    [local.aco]          # fields for a planner that is not the selected one (kept for later)
    [sequence]           # or [global]: sequencer = NAME, then its fields
    sequencer = "pso"
    [legs]               # LegParams fields
    [plan]               # start, closed, home = [x, y, z], seed, skip_unreachable
    [robot]              # RobotParams fields: TCP limits, weld/gun times, pose reference
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from weldpath.environment import EnvironmentParams, GridParams
from weldpath.environment.gun_access import GunAccessParams
from weldpath.environment.gun_rrt import PoseRepairParams
from weldpath.errors import InputError, ParameterError, WeldpathError
from weldpath.legs import LegParams
from weldpath.local import DEFAULT_PLANNER, PLANNERS
from weldpath.pipeline.arm import ArmParams
from weldpath.pipeline.gun import GunParams
from weldpath.pipeline.route import RouteParams
from weldpath.robot.collision import ArmCollisionParams
from weldpath.robot.motion.params import ArmLegParams
from weldpath.robot.params import RobotParams
from weldpath.robot.reach import ReachParams
from weldpath.util.builder import (
    build,
    check_keys,
    check_types,
    coerce_values,
    hints,
    suggestion,
    to_dict,
)
from weldpath.util.limits import MAX_COORD

#: The sequencer used when none is named.
DEFAULT_SEQUENCER = "auto"
SECTIONS = ("grid", "local", "sequence", "legs", "plan", "robot", "gun", "arm")
#: [arm] keys beside the reach parameters
_ARM_KEYS = (
    "name",
    "flange",
    "base_link",
    "base",
    "tool_length",
    "rotations",
    "base_z",
    "base_step",
    "base_clear",
    "home",
    "check_collisions",
)
#: [arm] keys of the arm's collision rule (ArmCollisionParams; its gun_clearance is [gun]'s)
_ARM_COLLISION_KEYS = (
    "arm_clearance",
    "self_clearance",
    "max_step_deg",
    "acm_samples",
    "torch_radius",
    "torch_taper",
    "torch_exempt",
    "torch_clearance",
)
#: [gun] keys beside the search parameters
_GUN_KEYS = ("name", "workers", "reroute_rounds")
_ENV_KEYS = ("max_snap", "far_warning_cells", "coarse_block")
#: Flat option names that mean the same in two sections and set both.
_SHARED: dict[str, tuple[str, ...]] = {"straight_first": ("legs", "local")}
_PLAN_KEYS = ("start", "closed", "home", "seed", "skip_unreachable", "approach", "objective")


def sequencer_params_type(name: str) -> type:
    """The params dataclass of the registered sequencer ``name``."""
    from weldpath.sequencing.registry import SEQUENCERS

    return SEQUENCERS[name].params_type


@dataclass(frozen=True)
class PlanParams:
    """Every parameter of a job; defaults reproduce ``weldpath plan`` with no options.

    Attributes
    ----------
    environment
        Grid model and virtual-joint parameters.
    local, local_params
        Local planner name (see ``weldpath.local.PLANNERS``) and its params (``None``: defaults).
    sequencer, sequencer_params
        Sequencer name (``weldpath.sequencing.registry.SEQUENCERS``, default ``auto``) and params.
    legs
        Leg-matrix options (straight first, lazy mode, cache, workers).
    start
        Joint id the sequence must start with; ``None``: free ends (the paper's open path).
    closed
        Return from the last joint to the first (a tour).
    home
        Robot home position (x, y, z) mm: the route starts and ends there (snapped to a free
        cell when there is a mesh). Implies a round trip, so it excludes ``closed``.
    seed
        Seeds every random choice (per-leg generators, the sequencer).
    skip_unreachable
        Plan the other joints when some cannot be reached (no virtual joint, or no
        collision-free leg to any other joint) and list them in ``Plan.unreachable``; without
        it such joints raise one :class:`~weldpath.errors.UnreachableJointsError` naming all.
    robot
        TCP limits, weld and gun times for the cycle time, and the tool-pose rule.
    approach
        Approach distance D, mm: legs run between approach points D along each joint's
        normal, and the torch moves straight in to the weld and back (weldpath.pipeline.approach);
        ``None`` (default, the paper's): legs between the virtual joints.
    objective
        ``"length"`` (default) or ``"time"``: what the sequencer minimises
        (weldpath.pipeline.objective).
    gun
        The spot-welding gun and its accessibility search (``[gun]``,
        :class:`~weldpath.pipeline.gun.GunParams`); no gun (default): the paper's point torch.
    arm
        The robot arm, where it stands and its reach rule (``[arm]``,
        :class:`~weldpath.pipeline.arm.ArmParams`); no arm (default): TCP poses only.
    """

    environment: EnvironmentParams = field(default_factory=EnvironmentParams)
    local: str = DEFAULT_PLANNER
    local_params: Any = None
    sequencer: str = DEFAULT_SEQUENCER
    sequencer_params: Any = None
    legs: LegParams = field(default_factory=LegParams)
    start: str | None = None
    closed: bool = False
    home: tuple[float, float, float] | None = None
    seed: int = 0
    skip_unreachable: bool = False
    robot: RobotParams = field(default_factory=RobotParams)
    approach: float | None = None
    gun: GunParams = field(default_factory=GunParams)
    arm: ArmParams = field(default_factory=ArmParams)
    objective: str = "length"

    def __post_init__(self) -> None:
        if isinstance(self.start, int) and not isinstance(self.start, bool):
            object.__setattr__(self, "start", str(self.start))  # a joint id may be given as 3
        check_types(self)  # (the hints: types, finite numbers, home as three floats)
        _check_plan_extras(self)
        spec = PLANNERS[self.local]  # ParameterError naming the choices
        if self.local_params is None:
            object.__setattr__(self, "local_params", spec.default_params())
        elif not isinstance(self.local_params, spec.params_type):
            raise ParameterError(
                f"local_params must be {spec.params_type.__name__} for planner "
                f"{self.local!r}, got {type(self.local_params).__name__}"
            )
        ptype = sequencer_params_type(self.sequencer)
        if self.sequencer_params is None:
            object.__setattr__(self, "sequencer_params", ptype())
        elif not isinstance(self.sequencer_params, ptype):
            raise ParameterError(
                f"sequencer_params must be {ptype.__name__} for sequencer "
                f"{self.sequencer!r}, got {type(self.sequencer_params).__name__}"
            )
        for obj in (self.local_params, self.sequencer_params):
            check_types(obj)  # (a registered params class that does not check itself)
        if self.home is not None:
            if not all(abs(v) <= MAX_COORD for v in self.home):
                raise ParameterError(f"home must be three finite numbers x, y, z; got {self.home}")
            if self.closed:
                raise ParameterError(
                    "a route from home already returns home: give home or closed, not both"
                )
        if self.seed < 0:
            raise ParameterError(f"seed must be an integer >= 0, got {self.seed!r}")

    @property
    def route(self) -> RouteParams:
        """The route stage's section (start, closed, home, approach, skip_unreachable)."""
        return RouteParams(self.start, self.closed, self.home, self.approach, self.skip_unreachable)

    # -- conversion ------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """Nested plain dict in the TOML layout (``None`` where TOML would omit the key)."""
        env = self.environment
        return {
            "grid": {**_fields(env.grid), **{k: getattr(env, k) for k in _ENV_KEYS}},
            "local": {"planner": self.local, **_fields(self.local_params)},
            "sequence": {"sequencer": self.sequencer, **_fields(self.sequencer_params)},
            "legs": _fields(self.legs),
            "plan": {
                "start": self.start,
                "closed": self.closed,
                "home": list(self.home) if self.home is not None else None,
                "seed": self.seed,
                "skip_unreachable": self.skip_unreachable,
                "approach": self.approach,
                "objective": self.objective,
            },
            "robot": _fields(self.robot),
            **(
                {
                    "gun": {
                        "name": self.gun.name,
                        "workers": self.gun.workers,
                        "reroute_rounds": self.gun.reroute_rounds,
                        **_fields(self.gun.access),
                        **_fields(self.gun.repair),
                    }
                }
                if self.gun.name is not None
                else {}
            ),
            **(
                {
                    "arm": {
                        **{k: getattr(self.arm, k) for k in _ARM_KEYS},
                        "base": (
                            self.arm.base if isinstance(self.arm.base, str) else list(self.arm.base)
                        ),
                        "home": None if self.arm.home is None else list(self.arm.home),
                        **_fields(self.arm.reach),
                        **{k: getattr(self.arm.collision, k) for k in _ARM_COLLISION_KEYS},
                        "legs": _fields(self.arm.legs),
                    }
                }
                if self.arm.name is not None
                else {}
            ),
        }

    def to_toml(self) -> str:
        """The parameters as a TOML file :meth:`from_toml` reads back (``None`` keys omitted)."""
        lines: list[str] = []
        for section, values in self.to_dict().items():
            lines.append(f"[{section}]")
            lines += [
                f"{k} = {_toml_value(v)}"
                for k, v in values.items()
                if v is not None and not isinstance(v, dict)
            ]
            lines.append("")
            for name, sub in values.items():  # sub-tables ([arm.legs])
                if isinstance(sub, dict):
                    lines.append(f"[{section}.{name}]")
                    lines += [f"{k} = {_toml_value(v)}" for k, v in sub.items() if v is not None]
                    lines.append("")
        return "\n".join(lines)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<config>") -> PlanParams:
        """Build from the nested layout of :meth:`to_dict` / a TOML file. Errors name
        ``source`` and the offending section and key."""
        data = dict(data)
        if "global" in data:
            if "sequence" in data:
                raise InputError("give [sequence] or [global], not both", path=source)
            data["sequence"] = data.pop("global")
        for name in data:
            if name not in SECTIONS:
                raise InputError(
                    f"unknown section [{name}]; known: " + ", ".join(f"[{s}]" for s in SECTIONS),
                    path=source,
                )
            if not isinstance(data[name], dict):
                raise InputError(f"[{name}] must be a table of key = value", path=source)
        try:
            grid_d = dict(data.get("grid", {}))
            check_keys(grid_d, [*hints(GridParams), *_ENV_KEYS], "[grid]", source)
            env_d = {k: grid_d.pop(k) for k in _ENV_KEYS if k in grid_d}
            grid = build(GridParams, grid_d, "[grid]", source)
            env = build(EnvironmentParams, {**env_d, "grid": grid}, "[grid]", source)
            local, local_params = _algorithm(
                data.get("local", {}), "local", "planner", DEFAULT_PLANNER, source
            )
            sequencer, seq_params = _algorithm(
                data.get("sequence", {}), "sequence", "sequencer", DEFAULT_SEQUENCER, source
            )
            legs = build(LegParams, data.get("legs", {}), "[legs]", source)
            plan_d = data.get("plan", {})
            if isinstance(plan_d.get("start"), int) and not isinstance(plan_d["start"], bool):
                plan_d = {**plan_d, "start": str(plan_d["start"])}  # (TOML: start = 3)
            plan_kw = coerce_values(cls, plan_d, "[plan]", source, keys=_PLAN_KEYS)
            robot = build(RobotParams, data.get("robot", {}), "[robot]", source)
            gun_d = dict(data.get("gun", {}))
            check_keys(
                gun_d,
                [*_GUN_KEYS, *hints(GunAccessParams), *hints(PoseRepairParams)],
                "[gun]",
                source,
            )
            gun_top = {k: gun_d.pop(k) for k in _GUN_KEYS if k in gun_d}
            repair_d = {k: gun_d.pop(k) for k in hints(PoseRepairParams) if k in gun_d}
            access = build(GunAccessParams, gun_d, "[gun]", source)
            repair = build(PoseRepairParams, repair_d, "[gun]", source)
            gun = build(GunParams, {**gun_top, "access": access, "repair": repair}, "[gun]", source)
            arm_d = dict(data.get("arm", {}))
            check_keys(
                arm_d,
                [*_ARM_KEYS, *hints(ReachParams), *_ARM_COLLISION_KEYS, "legs"],
                "[arm]",
                source,
            )
            arm_top = {k: arm_d.pop(k) for k in _ARM_KEYS if k in arm_d}
            coll_d = {k: arm_d.pop(k) for k in _ARM_COLLISION_KEYS if k in arm_d}
            collision = build(ArmCollisionParams, coll_d, "[arm]", source)
            for key in ("base", "home"):
                if isinstance(arm_top.get(key), list):
                    arm_top[key] = tuple(arm_top[key])
            legs_d = arm_d.pop("legs", {})
            if not isinstance(legs_d, dict):
                raise InputError("[arm.legs] must be a table of key = value", path=source)
            arm_legs = build(ArmLegParams, legs_d, "[arm.legs]", source)
            reach = build(ReachParams, arm_d, "[arm]", source)
            arm = build(
                ArmParams,
                {**arm_top, "reach": reach, "collision": collision, "legs": arm_legs},
                "[arm]",
                source,
            )
            return cls(
                environment=env,
                local=local,
                local_params=local_params,
                sequencer=sequencer,
                sequencer_params=seq_params,
                legs=legs,
                robot=robot,
                gun=gun,
                arm=arm,
                **plan_kw,
            )
        except InputError:
            raise
        except (WeldpathError, TypeError, ValueError) as exc:
            raise InputError(str(exc), path=source) from None

    @classmethod
    def from_toml(cls, path: str | Path) -> PlanParams:
        """Read a TOML configuration file (layout in the module docstring)."""
        from weldpath.inputs.files import read_text

        p = Path(path)
        try:
            data = tomllib.loads(read_text(p, "configuration file", kind="TOML"))  # bounded
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"invalid TOML: {exc}", path=str(p)) from None
        except RecursionError:
            raise InputError("invalid TOML: nested too deeply", path=str(p)) from None
        except OSError as exc:
            raise InputError(f"cannot read: {exc.strerror or exc}", path=str(p)) from None
        return cls.from_dict(data, source=str(p))

    @classmethod
    def from_options(cls, base: dict[str, Any] | None = None, **options: Any) -> PlanParams:
        """``base`` (nested dict) with flat keyword ``options`` applied on top: each option is
        looked up in [plan], [grid], [legs], the selected planner's and sequencer's fields
        (``local=`` and ``sequencer=`` pick them). A name found in two places must be given
        nested instead (``local_params={...}`` / ``sequencer_params={...}``)."""
        data = {k: dict(v) for k, v in (base or {}).items()}
        data.setdefault("local", {})
        data.setdefault("sequence", {})
        # another algorithm than the base's: its fields are dropped, as on the command line
        for option, section, key in (
            ("local", "local", "planner"),
            ("sequencer", "sequence", "sequencer"),
        ):
            name = options.pop(option, None)
            if name is not None:
                if data[section].get(key, name) != name:
                    data[section] = {}
                data[section][key] = name
        gun_name = options.pop("gun", None)  # gun="c-gun"; its search in gun_params={...}
        gun_values = options.pop("gun_params", None) or {}
        if gun_name is not None or gun_values:
            data.setdefault("gun", {}).update(gun_values)
            if gun_name is not None:
                data["gun"]["name"] = gun_name
        robot_name = options.pop("arm", None)  # arm="kr210"; the rest in arm_params={...}
        arm_values = options.pop("arm_params", None) or {}
        if robot_name is not None or arm_values:
            data.setdefault("arm", {}).update(arm_values)
            if robot_name is not None:
                data["arm"]["name"] = robot_name
        data["local"].update(options.pop("local_params", None) or {})
        data["sequence"].update(options.pop("sequencer_params", None) or {})
        planner = data["local"].get("planner", DEFAULT_PLANNER)
        seq = data["sequence"].get("sequencer", DEFAULT_SEQUENCER)
        owners = {
            "plan": set(_PLAN_KEYS),
            "grid": {f.name for f in fields(GridParams)} | set(_ENV_KEYS),
            "legs": {f.name for f in fields(LegParams)},
            "local": {f.name for f in fields(PLANNERS[planner].params_type)},
            "sequence": {f.name for f in fields(sequencer_params_type(seq))},
            "robot": {f.name for f in fields(RobotParams)},
        }
        for key, value in options.items():
            where = [s for s, names in owners.items() if key in names]
            if not where:
                close = suggestion(key, set().union(*owners.values()))
                hint = f"; {close}" if close else ""
                raise ParameterError(
                    f"unknown option {key!r} (not a plan, grid, legs, robot, {planner} or {seq} "
                    f"parameter{hint})"
                )
            if len(where) > 1 and set(where) != set(_SHARED.get(key, ())):
                raise ParameterError(
                    f"option {key!r} is ambiguous ({', '.join(where)}); "
                    "pass it in local_params= or sequencer_params="
                )
            for section in where:  # (a shared name means the same in every section)
                data.setdefault(section, {})[key] = value
        return cls.from_dict(data, source="<options>")


# -- layers: files and flags on top of each other ------------------------------------------


def config_layer(path: str | os.PathLike[str], explicit: bool = False) -> dict[str, Any]:
    """The nested parameters of a TOML file, or those a plan.json recorded (to repeat a run).

    ``explicit``: for a TOML file only the keys it sets (checked first, with errors naming the
    file), so that it can be layered over another file's; else every parameter with its
    default filled in."""
    p = Path(path)
    if p.suffix.lower() == ".json":
        from weldpath.outputs.plan_file import read_plan

        config = read_plan(p).parameters.get("config")
        if not isinstance(config, dict):
            raise InputError("plan file records no parameters.config to repeat", path=str(p))
        return config
    full = PlanParams.from_toml(p)
    if not explicit:
        return full.to_dict()
    from weldpath.inputs.files import read_text

    return tomllib.loads(read_text(p, "configuration file"))


def merge_layers(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Nested parameters ``over`` on top of ``base``, section by section; a layer that picks
    another planner or sequencer drops the fields set for the previous one (they belonged to
    the other algorithm)."""
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    for section, values in over.items():
        if not isinstance(values, dict):
            out[section] = values
            continue
        cur = out.setdefault(section, {})
        for key in ("planner", "sequencer"):
            if key in values and cur.get(key) not in (None, values[key]):
                cur = {k: v for k, v in cur.items() if isinstance(v, dict)}
                out[section] = cur
        cur.update(values)
    return out


# -- helpers -------------------------------------------------------------------------------


def _check_plan_extras(p: PlanParams) -> None:
    """Range checks of ``approach`` and ``objective`` (their types: :func:`check_types`)."""
    if p.approach is not None and p.approach <= 0:
        raise ParameterError(f"approach must be a distance > 0 mm, got {p.approach!r}")
    if p.objective not in ("length", "time"):
        raise ParameterError(f"objective must be 'length' or 'time', got {p.objective!r}")


def _fields(obj: Any) -> dict[str, Any]:
    """The flat fields of a params dataclass as JSON/TOML-friendly values (nested sections
    left out: the TOML layout places them)."""
    return {k: v for k, v in to_dict(obj).items() if not isinstance(v, dict)}


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _algorithm(
    section: dict[str, Any], name: str, key: str, default: str, source: str
) -> tuple[str, Any]:
    """(algorithm name, its params) from a [local] / [sequence] section; sub-tables named after
    algorithms hold their fields, flat keys apply to the selected one."""
    from weldpath.sequencing.registry import SEQUENCERS

    registry = PLANNERS if name == "local" else SEQUENCERS
    names = set(registry)  # (``in`` on a Registry raises for unknown names)
    chosen = section.get(key, default)
    if not isinstance(chosen, str) or chosen not in names:
        raise InputError(
            f"[{name}] {key} = {chosen!r} is not one of: " + ", ".join(sorted(registry)),
            path=source,
        )
    flat = {k: v for k, v in section.items() if k != key and not isinstance(v, dict)}
    for sub, values in section.items():
        if isinstance(values, dict) and sub not in names:
            raise InputError(
                f"unknown table [{name}.{sub}]; sub-tables are named after a "
                f"{key}: {', '.join(sorted(registry))}",
                path=source,
            )
    values = {**section.get(chosen, {}), **flat}
    return chosen, build(registry[chosen].params_type, values, f"[{name}] ({key} {chosen})", source)
