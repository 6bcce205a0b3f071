"""One summary of a plan, read by every renderer: the CLI's text and ``--json``, the report's
summary table and the batch summary (``summary.csv``/``summary.html``).

:meth:`PlanSummary.of` reads a :class:`~weldpath.model.plan.Plan` once; the renderers format
its fields and compute nothing of their own, so the four views cannot disagree.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from weldpath.model.plan import CycleTime, Objective, Plan, Unreachable
from weldpath.model.statistics import LegStats


@dataclass(frozen=True)
class LegCounts:
    """How the plan's legs were found (the plan file's ``statistics.legs``)."""

    legs: int = 0  #: legs the run needed (pairs of the leg matrix it looked at)
    straight: int = 0  #: the straight segment was clear
    planned: int = 0  #: the local planner ran
    cached: int = 0  #: read from the leg cache
    no_path: int = 0  #: no collision-free path found
    lazy_rounds: int = 0  #: lazy rounds (0: every pair planned at once)

    @classmethod
    def of(cls, stats: LegStats) -> LegCounts:
        return cls(*(int(getattr(stats, f.name) or 0) for f in dataclasses.fields(cls)))


@dataclass(frozen=True)
class GunSummary:
    """The gun's part of a plan made with one (the plan file's ``gun``)."""

    name: str
    welds: int  #: welds the gun reaches with a clear approach and welds in this plan
    legs_proven: int  #: legs with ``tcp_poses`` proven clear for the open gun
    legs_repaired: int  #: of those, legs the planned path did not clear (``+gun-`` planners)
    legs_unproven: int  #: legs listed in ``gun.unproven_legs`` (no programs are written)
    reroutes: int  #: times the order was sought again around unproven legs
    avoided_pairs: int  #: joint pairs the route was kept off

    @classmethod
    def of(cls, plan: Plan) -> GunSummary | None:
        g = plan.gun
        if g is None:
            return None
        unproven = len(g.unproven_legs)
        return cls(
            name=g.name,
            welds=len(g.welds),
            legs_proven=len(plan.legs) - unproven,
            legs_repaired=sum("+gun-" in leg.planner for leg in plan.legs),
            legs_unproven=unproven,
            reroutes=int(g.reroutes),
            avoided_pairs=len(g.avoided),
        )

    def line(self) -> str:
        """``c-gun: 17 welds; 9 legs proven clear (2 repaired), 0 unproven; ...``."""
        text = (
            f"{self.name}: {self.welds} welds; {self.legs_proven} legs proven clear "
            f"({self.legs_repaired} repaired), {self.legs_unproven} unproven"
        )
        if self.reroutes:
            text += (
                f"; order sought again {self.reroutes} time{'s' if self.reroutes != 1 else ''}"
                f" around {self.avoided_pairs} pair{'s' if self.avoided_pairs != 1 else ''}"
            )
        return text


@dataclass(frozen=True)
class PlanSummary:
    """The headline facts of a plan, in the plan's units (mm, s)."""

    sequence: tuple[str, ...]
    route: str  #: the visiting order as text: ``a-b-c``, ``home-a-b-home``, ``a-b-a`` (closed)
    joints: int
    welded: int
    legs_in_route: int
    total_length: float
    lower_bound: float | None
    gap: float | None
    optimal: bool | None
    closed: bool
    home: tuple[float, float, float] | None
    times: dict[str, float]
    legs: LegCounts
    #: the plan file's ``statistics.legs`` as written (every key, for ``--json``)
    leg_stats: dict[str, Any] = field(default_factory=dict)
    cycle_time: CycleTime | None = None
    sequencer: str | None = None
    local: str | None = None
    objective: Objective | None = None
    unreachable: tuple[Unreachable, ...] = ()
    gun: GunSummary | None = None

    @classmethod
    def of(cls, plan: Plan) -> PlanSummary:
        stats = plan.statistics
        route = "-".join(plan.sequence)
        if plan.home is not None:
            route = f"home-{route}-home"
        elif plan.closed and plan.sequence:
            route += f"-{plan.sequence[0]}"
        home = None
        if plan.home is not None:
            home = (float(plan.home[0]), float(plan.home[1]), float(plan.home[2]))
        return cls(
            sequence=tuple(plan.sequence),
            route=route,
            joints=len(plan.joints),
            welded=len(plan.sequence),
            legs_in_route=len(plan.legs),
            total_length=float(plan.total_length),
            lower_bound=plan.lower_bound,
            gap=plan.gap,
            optimal=plan.optimal,
            closed=bool(plan.closed),
            home=home,
            times=dict(plan.times),
            legs=LegCounts.of(stats.legs),
            leg_stats=stats.legs.to_dict(),
            cycle_time=plan.cycle_time,
            sequencer=None if stats.sequencer is None else stats.sequencer.name,
            local=plan.parameters.get("local") if isinstance(plan.parameters, dict) else None,
            objective=plan.objective,
            unreachable=tuple(plan.unreachable),
            gun=GunSummary.of(plan),
        )

    def to_dict(self) -> dict[str, Any]:
        """The ``--json`` summary of ``weldpath plan`` and ``demo`` (docs/python-api.md)."""
        return {
            "sequence": list(self.sequence),
            "total_length": self.total_length,
            "lower_bound": self.lower_bound,
            "gap": self.gap,
            "optimal": self.optimal,
            "closed": self.closed,
            "home": None if self.home is None else list(self.home),
            "times": dict(self.times),
            "legs": dict(self.leg_stats),
            "cycle_time": None if self.cycle_time is None else dataclasses.asdict(self.cycle_time),
            "sequencer": self.sequencer,
            "objective": None
            if self.objective is None
            else {**dataclasses.asdict(self.objective), "gap": self.objective.gap},
            "unreachable": [{"id": u.id, "reason": u.reason} for u in self.unreachable],
            **({} if self.gun is None else {"gun": dataclasses.asdict(self.gun)}),
        }

    def unreachable_line(self, shown: int = 10) -> str:
        """``N joints skipped, not welded: a (reason), b (reason) ... and k more``."""
        n = len(self.unreachable)
        ids = ", ".join(f"{u.id} ({u.reason})" for u in self.unreachable[:shown])
        more = f" ... and {n - shown} more" if n > shown else ""
        return f"{n} joint{'s' if n != 1 else ''} skipped, not welded: {ids}{more}"

    def bound_text(self) -> str:
        """`` (optimal for these legs)`` or `` (lower bound B mm, gap G %)`` or ``""``."""
        if self.optimal:
            return " (optimal for these legs)"
        if self.lower_bound is not None and self.gap is not None:
            return f" (lower bound {self.lower_bound:.2f} mm, gap {100 * self.gap:.2f} %)"
        return ""
