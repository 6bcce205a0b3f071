"""What a run cost and found, per stage: the plan file's ``statistics`` as typed records.

:class:`PlanStatistics` has one field per stage that reports (the legs and their rounds, the
sequencer, the coarse level, the environment, the arm). :meth:`PlanStatistics.to_dict` writes
the plan file's ``statistics`` object and :meth:`PlanStatistics.from_dict` reads it back; keys
this version does not know (a newer weldpath's, another tool's) are kept in ``other`` and
written back unchanged. docs/plan-format.md lists the fields.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

Scalar = float | int | str


class StatisticsError(ValueError):
    """A plan file's ``statistics`` field of the wrong type (the plan reader turns it into a
    ``PlanFileError``; the model does not import :mod:`weldpath.errors`, which imports it)."""


@dataclass
class LegStats:
    """What planning the legs of a matrix cost, added up over its rounds (the plan file's
    ``statistics.legs``; the leg matrix adds to it round by round)."""

    legs: int = 0  #: pairs looked at (needed by an order, the bound or the first round)
    cached: int = 0  #: read from the disk cache
    straight: int = 0  #: the straight segment was clear
    planned: int = 0  #: the local planner ran and found a path
    capped: int = 0  #: the planner's budget ran out
    no_path: float = 0.0  #: pairs without a collision-free path (not counting capped ones)
    planner_time_s: float = 0.0  #: summed over the legs planned
    time_s: float = 0.0  #: wall time of the planning calls
    lazy_rounds: int | None = None  #: lazy mode: sequence/plan rounds until settled
    estimate_time_s: float | None = None  #: lazy mode: the coarse estimates
    #: relaxed bound rounds (``LegParams.bound_relaxed``): pairs searched, pairs raised above
    #: their previous bound, cells expanded, seconds (docs/lower-bound.md)
    relaxed_searches: int | None = None
    relaxed_raised: int | None = None
    relaxed_expansions: int | None = None
    relaxed_time_s: float | None = None
    #: escape floods (``LegParams.bound_escape``): floods run, pairs raised above the straight
    #: line, cells reached, seconds (docs/lower-bound.md, "escape radius")
    escape_floods: int | None = None
    escape_raised: int | None = None
    escape_cells: int | None = None
    escape_time_s: float | None = None
    #: ellipse floods (``LegParams.bound_ellipse``): rounds, floods run, pairs raised above
    #: their previous bound, nodes reached, seconds (docs/lower-bound.md, "ellipse")
    ellipse_rounds: int | None = None
    ellipse_floods: int | None = None
    ellipse_raised: int | None = None
    ellipse_cells: int | None = None
    ellipse_time_s: float | None = None

    def to_dict(self) -> dict[str, float]:
        """As the plan file writes it (the lazy-mode fields only when set)."""
        out: dict[str, float] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is not None:
                out[f.name] = v
        return out

    @classmethod
    def from_dict(cls, d: Any, where: str = "statistics.legs") -> LegStats:
        """The record of a plan file's ``statistics.legs`` (missing counts are 0)."""
        d = _object(d, where)
        kw: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            if f.name in d and d[f.name] is not None:
                kw[f.name] = _number(d[f.name], f"{where}.{f.name}")
        return cls(**kw)


@dataclass(frozen=True)
class LegRound:
    """One planning call (lazy mode: one round): its label and what it planned."""

    label: str
    legs: int
    cached: int
    straight: int
    planned: int
    no_path: int
    capped: int
    time_s: float

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Any, where: str) -> LegRound:
        d = _object(d, where)
        label = d.get("label", "")
        if not isinstance(label, str):
            raise StatisticsError(f"{where}.label: expected a string")
        nums = {
            f.name: _number(d.get(f.name, 0), f"{where}.{f.name}")
            for f in dataclasses.fields(cls)
            if f.name != "label"
        }
        return cls(label=label, **nums)


@dataclass(frozen=True)
class SequencerStats:
    """The sequencer's run (``statistics.sequencer``): its name, iterations, seconds, whether
    it proved the order optimal, the route length it returned, its history (best length after
    each iteration, may be empty) and its own scalar statistics."""

    name: str
    iterations: int = 0
    time_s: float = 0.0
    optimal: bool | None = None
    length: float = math.nan
    history: tuple[float | None, ...] = ()
    stats: Mapping[str, Scalar] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "iterations": self.iterations,
            "time_s": self.time_s,
            "optimal": self.optimal,
            "length": self.length,
            "history": list(self.history),
            "stats": dict(self.stats),
        }

    @classmethod
    def from_dict(cls, d: Any, where: str = "statistics.sequencer") -> SequencerStats:
        d = _object(d, where)
        name = d.get("name", "")
        if not isinstance(name, str):
            raise StatisticsError(f"{where}.name: expected a string")
        optimal = d.get("optimal")
        if optimal is not None and not isinstance(optimal, bool):
            raise StatisticsError(f"{where}.optimal: expected true, false or null")
        history = d.get("history", [])
        if not isinstance(history, list):
            raise StatisticsError(f"{where}.history: expected a list")
        stats = _object(d.get("stats", {}), f"{where}.stats")
        for k, v in stats.items():
            if not isinstance(v, int | float | str) and v is not None:
                raise StatisticsError(f"{where}.stats.{k}: expected a number or a string")
        length = d.get("length")
        return cls(
            name=name,
            iterations=int(_number(d.get("iterations", 0), f"{where}.iterations")),
            time_s=_number(d.get("time_s", 0.0), f"{where}.time_s"),
            optimal=optimal,
            length=math.nan if length is None else _number(length, f"{where}.length"),
            history=tuple(
                None if h is None else _number(h, f"{where}.history[{i}]")
                for i, h in enumerate(history)
            ),
            stats={k: v for k, v in stats.items() if v is not None},
        )


@dataclass(frozen=True)
class CoarseStats:
    """The coarse level of the grid (``statistics.coarse``): block size in cells, regions,
    region adjacencies, seconds to build, memory."""

    block: int
    regions: int
    edges: int
    time_s: float
    bytes: int

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Any, where: str = "statistics.coarse") -> CoarseStats:
        d = _object(d, where)
        return cls(
            **{
                f.name: _number(d.get(f.name, 0), f"{where}.{f.name}")
                for f in dataclasses.fields(cls)
            }
        )


@dataclass(frozen=True)
class EnvironmentStats:
    """The grid (``statistics.environment``): its shape and cells, the obstacle cells, seconds
    to build, its warnings and each joint's virtual-joint offset (mm)."""

    shape: tuple[int, ...]
    cells: int
    obstacle_cells: int
    time_s: float
    warnings: tuple[str, ...] = ()
    virtual_offsets: Mapping[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "shape": list(self.shape),
            "cells": self.cells,
            "obstacle_cells": self.obstacle_cells,
            "time_s": self.time_s,
            "warnings": list(self.warnings),
            "virtual_offsets": dict(self.virtual_offsets),
        }

    @classmethod
    def from_dict(cls, d: Any, where: str = "statistics.environment") -> EnvironmentStats:
        d = _object(d, where)
        shape = d.get("shape", [])
        warnings = d.get("warnings", [])
        if not isinstance(shape, list) or not isinstance(warnings, list):
            raise StatisticsError(f"{where}: shape and warnings must be lists")
        offsets = _object(d.get("virtual_offsets", {}), f"{where}.virtual_offsets")
        return cls(
            shape=tuple(int(_number(s, f"{where}.shape")) for s in shape),
            cells=int(_number(d.get("cells", 0), f"{where}.cells")),
            obstacle_cells=int(_number(d.get("obstacle_cells", 0), f"{where}.obstacle_cells")),
            time_s=_number(d.get("time_s", 0.0), f"{where}.time_s"),
            warnings=tuple(str(w) for w in warnings),
            virtual_offsets={
                str(k): _number(v, f"{where}.virtual_offsets.{k}") for k, v in offsets.items()
            },
        )


@dataclass(frozen=True)
class PlacementStats:
    """The placement search's result (``statistics.arm.placement``, with ``--robot-base
    auto``): the base ``(x, y, z, rz)`` (mm, degrees), the welds it serves of those searched
    for, the tie-break (summed joint-limit room), the bases counted and the seconds taken;
    ``clear``: the welds it serves with the arm (links, and gun away from the weld) clear of
    the part and itself (``None``: not tested, no workpiece mesh or collisions off), from
    ``clear_searched`` bases counted that way in ``clear_time_s`` (part of ``time_s``)."""

    base: tuple[float, float, float, float]
    served: int
    welds: int
    room: float
    searched: int
    time_s: float
    clear: int | None = None
    clear_searched: int = 0
    clear_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "base": list(self.base)}

    @classmethod
    def from_dict(cls, d: Any, where: str = "statistics.arm.placement") -> PlacementStats:
        d = _object(d, where)
        base = d.get("base")
        if not isinstance(base, list) or len(base) != 4:
            raise StatisticsError(f"{where}.base: expected [x, y, z, rz]")
        x, y, z, rz = (float(_number(v, f"{where}.base")) for v in base)
        return cls(
            base=(x, y, z, rz),
            served=int(_number(d.get("served", 0), f"{where}.served")),
            welds=int(_number(d.get("welds", 0), f"{where}.welds")),
            room=float(_number(d.get("room", 0.0), f"{where}.room")),
            searched=int(_number(d.get("searched", 0), f"{where}.searched")),
            time_s=float(_number(d.get("time_s", 0.0), f"{where}.time_s")),
            clear=None if d.get("clear") is None else int(_number(d["clear"], f"{where}.clear")),
            clear_searched=int(_number(d.get("clear_searched", 0), f"{where}.clear_searched")),
            clear_time_s=float(_number(d.get("clear_time_s", 0.0), f"{where}.clear_time_s")),
        )


@dataclass(frozen=True)
class ArmLegStats:
    """The arm's joint-space legs (``statistics.arm.legs``): how many followed the TCP guide,
    needed RRT-Connect or stayed unproven; whether the arm collision scene was there
    (``collision_checked``); the planner's name; seconds of the stage; the median RRT
    iterations and summed RRT seconds; the summed motion time and the cycle time (``None``
    while a leg is unproven); under ``--objective time`` what the order minimised
    (``objective``) and a lower bound of the summed motion time of any order."""

    guided: int = 0
    rrt: int = 0
    unproven: int = 0
    collision_checked: bool = False
    planner: str = ""
    seconds: float = 0.0
    rrt_iterations_median: float = 0.0
    rrt_seconds_total: float = 0.0
    motion_s: float = 0.0
    cycle_time_s: float | None = None
    objective: str | None = None
    objective_bound_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        for key in ("objective", "objective_bound_s"):
            if out[key] is None:
                del out[key]
        return out

    @classmethod
    def from_dict(cls, d: Any, where: str = "statistics.arm.legs") -> ArmLegStats:
        d = _object(d, where)
        checked = d.get("collision_checked", False)
        texts = {k: d.get(k) for k in ("planner", "objective")}
        if not isinstance(checked, bool):
            raise StatisticsError(f"{where}.collision_checked: expected true or false")
        for k, v in texts.items():
            if v is not None and not isinstance(v, str):
                raise StatisticsError(f"{where}.{k}: expected a string")

        def num(key: str, default: float | None = 0.0) -> Any:
            v = d.get(key, default)
            return None if v is None else _number(v, f"{where}.{key}")

        return cls(
            guided=int(num("guided")),
            rrt=int(num("rrt")),
            unproven=int(num("unproven")),
            collision_checked=checked,
            planner=texts["planner"] or "",
            seconds=float(num("seconds")),
            rrt_iterations_median=float(num("rrt_iterations_median")),
            rrt_seconds_total=float(num("rrt_seconds_total")),
            motion_s=float(num("motion_s")),
            cycle_time_s=num("cycle_time_s", None),
            objective=texts["objective"],
            objective_bound_s=num("objective_bound_s", None),
        )


@dataclass(frozen=True)
class ArmStats:
    """The arm's configurations along the route (``statistics.arm``): the robot, its IK kind,
    the welds it serves, the candidate poses weighed, the dynamic programme's cost, the posture
    flips, the largest axis 4/6 turn between consecutive welds, the placement search and the
    joint-space legs."""

    robot: str
    ik: str
    welds: int
    candidates: int
    cost: float
    flips: int
    largest_wrist_turn_deg: float
    placement: PlacementStats | None = None  #: with ``--robot-base auto``
    legs: ArmLegStats | None = None  #: the joint-space legs

    def to_dict(self) -> dict[str, Any]:
        out = {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.name not in ("placement", "legs")
        }
        if self.placement is not None:
            out["placement"] = self.placement.to_dict()
        if self.legs is not None:
            out["legs"] = self.legs.to_dict()
        return out

    @classmethod
    def from_dict(cls, d: Any, where: str = "statistics.arm") -> ArmStats:
        d = _object(d, where)
        text = {k: d.get(k, "") for k in ("robot", "ik")}
        for k, v in text.items():
            if not isinstance(v, str):
                raise StatisticsError(f"{where}.{k}: expected a string")
        nums = {
            k: _number(d.get(k, 0), f"{where}.{k}")
            for k in ("welds", "candidates", "cost", "flips", "largest_wrist_turn_deg")
        }
        return cls(
            robot=text["robot"],
            ik=text["ik"],
            welds=int(nums["welds"]),
            candidates=int(nums["candidates"]),
            cost=float(nums["cost"]),
            flips=int(nums["flips"]),
            largest_wrist_turn_deg=float(nums["largest_wrist_turn_deg"]),
            placement=None
            if d.get("placement") is None
            else PlacementStats.from_dict(d["placement"], f"{where}.placement"),
            legs=None
            if d.get("legs") is None
            else ArmLegStats.from_dict(d["legs"], f"{where}.legs"),
        )


#: the sections :class:`PlanStatistics` reads; any other key is kept in ``other``
_KNOWN = ("legs", "leg_rounds", "sequencer", "coarse", "environment", "arm")


@dataclass(frozen=True)
class PlanStatistics:
    """The plan file's ``statistics``: one record per stage that reports.

    ``coarse`` and ``environment`` are ``None`` for a plan made without meshes (and
    ``coarse`` also when the environment has no coarse level: ``has_environment`` tells the
    two apart, as the file does by writing ``"coarse": null``); ``arm`` is ``None`` without a
    robot; ``other`` holds the keys of a file this version does not know."""

    legs: LegStats = field(default_factory=LegStats)
    leg_rounds: tuple[LegRound, ...] = ()
    sequencer: SequencerStats | None = None
    coarse: CoarseStats | None = None
    environment: EnvironmentStats | None = None
    arm: ArmStats | None = None
    other: Mapping[str, Any] = field(default_factory=dict)

    @property
    def has_environment(self) -> bool:
        return self.environment is not None

    def to_dict(self) -> dict[str, Any]:
        """The plan file's ``statistics`` object."""
        out: dict[str, Any] = {
            "legs": self.legs.to_dict(),
            "leg_rounds": [r.to_dict() for r in self.leg_rounds],
        }
        if self.sequencer is not None:
            out["sequencer"] = self.sequencer.to_dict()
        if self.environment is not None or self.coarse is not None:
            out["coarse"] = None if self.coarse is None else self.coarse.to_dict()
        if self.environment is not None:
            out["environment"] = self.environment.to_dict()
        if self.arm is not None:
            out["arm"] = self.arm.to_dict()
        for k, v in self.other.items():
            out.setdefault(k, v)
        return out

    @classmethod
    def from_dict(cls, d: Any) -> PlanStatistics:
        """The record of a plan file's ``statistics``; :class:`StatisticsError` names a bad
        field."""
        d = _object(d, "statistics")
        rounds = d.get("leg_rounds", [])
        if not isinstance(rounds, list):
            raise StatisticsError("statistics.leg_rounds: expected a list")

        def section(key: str, kind: Any) -> Any:
            v = d.get(key)
            return None if v is None else kind.from_dict(v, f"statistics.{key}")

        return cls(
            legs=LegStats.from_dict(d.get("legs", {})),
            leg_rounds=tuple(
                LegRound.from_dict(r, f"statistics.leg_rounds[{i}]") for i, r in enumerate(rounds)
            ),
            sequencer=section("sequencer", SequencerStats),
            coarse=section("coarse", CoarseStats),
            environment=section("environment", EnvironmentStats),
            arm=section("arm", ArmStats),
            other={k: v for k, v in d.items() if k not in _KNOWN},
        )


def _object(d: Any, where: str) -> dict[str, Any]:
    if not isinstance(d, dict):
        raise StatisticsError(f"{where}: expected an object")
    return d


def _number(v: Any, where: str) -> Any:
    """``v`` when it is an int or a float (not a bool), else StatisticsError."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise StatisticsError(f"{where}: expected a number, got {v!r}")
    return v
