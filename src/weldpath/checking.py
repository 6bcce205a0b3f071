"""Verify a plan on its own, whatever produced it (``weldpath check PLAN.json``).

Checks, each reported with the leg and the numbers when it fails:

* ``sequence``: every joint is either visited exactly once or listed once in ``unreachable``
  (skipped, with its reason), never both; no unknown ids; home/closed conventions (with home
  the legs run home -> ... -> home; closed adds the leg back to the first joint);
* ``legs``: leg k goes from the k-th to the (k+1)-th stop of the route, ends where leg k+1
  starts, and starts/ends at the virtual joints of its ids (or at home);
* ``length``: each stated leg length equals its polyline length, and ``total_length`` the sum
  (relative tolerance 1e-6);
* ``clearance``: every segment keeps the plan's ``parameters.clearance`` from the meshes named
  in the plan, exactly (segment-vs-triangle distance, not sampled cell centres), with the
  planners' end-point rule: a segment may not come closer than ``min(clearance, d(a), d(b))``
  for its end points ``a``, ``b``, and never touch the mesh (tolerance 1e-6 mm).

Mesh files are loaded relative to the plan file; a sha256 that differs from the plan's is a
warning (the plan was made for another version of the part), a missing mesh a failure.
"""

from __future__ import annotations

import itertools
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from weldpath.checking_approach import check_approaches, leg_ends
from weldpath.environment.clearance import ClearanceChecker
from weldpath.errors import WeldpathError
from weldpath.inputs.mesh import file_sha256, load_workpiece
from weldpath.plan_data import Plan

log = logging.getLogger(__name__)

RTOL = 1e-6  #: relative tolerance of lengths
TOL = 1e-6  #: mm, tolerance of positions and clearances
HOME = "home"


@dataclass(frozen=True)
class Failure:
    """One failed check: which (``check``), where (``leg`` index or None) and why."""

    check: str
    message: str
    leg: int | None = None
    values: dict[str, Any] = field(default_factory=dict)

    def __str__(self) -> str:
        where = f"leg {self.leg}: " if self.leg is not None else ""
        return f"{self.check}: {where}{self.message}"


@dataclass
class CheckReport:
    """All failures and warnings of one plan, and what was checked."""

    failures: list[Failure] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    checked: dict[str, Any] = field(default_factory=dict)
    #: joints the plan skips as unreachable: ``{"id", "reason"}`` each
    unreachable: list[dict[str, str]] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failures

    def fail(self, check: str, message: str, leg: int | None = None, **values: Any) -> None:
        self.failures.append(Failure(check, message, leg, values))

    def to_dict(self) -> dict[str, Any]:
        return {"ok": self.ok, "failures": [{"check": f.check, "leg": f.leg,
                                             "message": f.message, "values": f.values}
                                            for f in self.failures],
                "warnings": list(self.warnings), "checked": dict(self.checked),
                "unreachable": [dict(u) for u in self.unreachable]}


def check_plan(plan: Plan, clearance: float | None = None, check_meshes: bool = True
               ) -> CheckReport:
    """Run every check on ``plan``; mesh paths are taken as stored in it (absolute after
    :func:`~weldpath.outputs.plan_file.read_plan`). ``clearance`` overrides the plan's."""
    report = CheckReport()
    route = check_sequence(plan, report)
    check_legs(plan, route, report)
    check_lengths(plan, report)
    if check_meshes:
        need = clearance if clearance is not None else plan.parameters.get("clearance", 0.0)
        check_clearance(plan, float(need or 0.0), report)
        check_approaches(plan, float(need or 0.0), report)
    report.checked["legs"] = len(plan.legs)
    report.checked["joints"] = len(plan.joints)
    report.checked["unreachable"] = len(plan.unreachable)
    report.unreachable = [{"id": u.id, "reason": u.reason} for u in plan.unreachable]
    return report


def check_sequence(plan: Plan, report: CheckReport) -> list[str] | None:
    """Sequence and route conventions; returns the expected stops (ids) of the route."""
    ids = [j.id for j in plan.joints]
    for jid, count in _counts(ids).items():
        if count > 1:
            report.fail("sequence", f"joint id {jid!r} appears {count} times in joints")
    seq = list(plan.sequence)
    known = set(ids)
    for jid, count in _counts(seq).items():
        if jid not in known:
            report.fail("sequence", f"sequence visits {jid!r}, which is not a joint")
        elif count > 1:
            report.fail("sequence", f"joint {jid} is visited {count} times")
    skipped = [u.id for u in plan.unreachable]
    for jid, count in _counts(skipped).items():
        if jid not in known:
            report.fail("sequence", f"unreachable lists {jid!r}, which is not a joint")
        elif count > 1:
            report.fail("sequence", f"joint {jid} is listed {count} times as unreachable")
    visited, listed = set(seq), set(skipped)
    for j in plan.joints:
        if j.id in visited and j.id in listed:
            report.fail("sequence", f"joint {j.id} is visited but also listed as unreachable")
        elif j.id not in visited and j.id not in listed:
            report.fail("sequence", f"joint {j.id} is never visited (nor listed as "
                        "unreachable)")
        elif j.id in visited and j.virtual is None:
            report.fail("sequence", f"joint {j.id} is visited but has no virtual joint")
    if plan.home is not None and plan.closed:
        report.fail("sequence", "a plan with home must not also be closed")
    if not seq:
        return None
    route = list(seq)
    if plan.home is not None:
        route = [HOME, *route, HOME]
    elif plan.closed:
        route.append(route[0])
    if len(plan.legs) != len(route) - 1:
        kind = "home round trip" if plan.home is not None else "closed tour" if plan.closed \
            else "open path"
        report.fail("sequence", f"{len(plan.legs)} legs for a {kind} through {len(seq)} joints "
                    f"(expected {len(route) - 1})", legs=len(plan.legs), expected=len(route) - 1)
    return route


def check_legs(plan: Plan, route: list[str] | None, report: CheckReport) -> None:
    """Legs follow the route, join up, and start/end at the virtual joints of their ids."""
    virtual = leg_ends(plan)  # approach points where the plan has them
    for k, leg in enumerate(plan.legs):
        if route is not None and k + 1 < len(route) and (leg.from_id, leg.to_id) != (
                route[k], route[k + 1]):
            report.fail("legs", f"goes {leg.from_id} -> {leg.to_id}, but the sequence has "
                        f"{route[k]} -> {route[k + 1]}", k)
        wp = np.asarray(leg.waypoints, dtype=np.float64).reshape(-1, 3)
        if len(wp) == 0 or not np.isfinite(wp).all():
            report.fail("legs", "has no waypoints or non-finite coordinates", k)
            continue
        for end, jid, point in (("starts", leg.from_id, wp[0]), ("ends", leg.to_id, wp[-1])):
            if jid not in virtual:
                known = any(j.id == jid for j in plan.joints)
                report.fail("legs", f"{end} at joint {jid}, which has no virtual joint" if known
                            else f"{end} at unknown id {jid!r}", k)
                continue
            off = float(np.linalg.norm(point - virtual[jid]))
            if off > TOL:
                what = "home" if jid == HOME else f"the virtual joint of {jid}"
                report.fail("legs", f"{end} {off:.6g} mm away from {what}", k,
                            offset=off, point=point.tolist(), expected=virtual[jid].tolist())
        if k + 1 < len(plan.legs):
            nxt = np.asarray(plan.legs[k + 1].waypoints).reshape(-1, 3)
            if len(nxt):
                gap = float(np.linalg.norm(wp[-1] - nxt[0]))
                if gap > TOL:
                    report.fail("legs", f"ends {gap:.6g} mm from where leg {k + 1} starts", k,
                                gap=gap)


def check_lengths(plan: Plan, report: CheckReport) -> None:
    """Stated lengths equal polyline lengths; the total equals their sum."""
    total = 0.0
    for k, leg in enumerate(plan.legs):
        wp = np.asarray(leg.waypoints, dtype=np.float64).reshape(-1, 3)
        real = float(np.linalg.norm(np.diff(wp, axis=0), axis=1).sum()) if len(wp) > 1 else 0.0
        if not _close(leg.length, real):
            report.fail("length", f"states {leg.length:.6f} mm, its waypoints measure "
                        f"{real:.6f} mm", k, stated=leg.length, measured=real)
        total += leg.length
    if not _close(plan.total_length, total):
        report.fail("length", f"total_length is {plan.total_length:.6f} mm, the legs sum to "
                    f"{total:.6f} mm", stated=plan.total_length, measured=total)


def check_clearance(plan: Plan, clearance: float, report: CheckReport) -> None:
    """Exact segment-vs-mesh distance of every segment, by the end-point rule."""
    if not plan.meshes:
        report.warnings.append("the plan names no meshes: clearance not checked")
        report.checked["clearance"] = "skipped (no meshes)"
        return
    paths = []
    for m in plan.meshes:
        p = Path(m.path)
        if not p.is_file():
            report.fail("clearance", f"mesh {m.path} not found: cannot check clearance")
            continue
        digest = file_sha256(p)
        if digest != m.sha256:
            report.warnings.append(f"mesh {m.path} has sha256 {digest[:12]}..., the plan was "
                                   f"made for {m.sha256[:12]}...: it may be another version")
        paths.append(p)
    if len(paths) < len(plan.meshes):
        return
    try:
        work = load_workpiece(paths)
    except WeldpathError as exc:
        report.fail("clearance", f"cannot load the meshes: {exc}")
        return
    checker = ClearanceChecker.build(work.triangles, max(clearance, 1.0) * 2.0)
    worst = math.inf
    for k, leg in enumerate(plan.legs):
        wp = np.ascontiguousarray(leg.waypoints, dtype=np.float64).reshape(-1, 3)
        if len(wp) == 0 or not np.isfinite(wp).all():
            continue
        ends = checker.point_distance(wp)
        segs = checker.polyline_distances(wp) if len(wp) > 1 else ends[:1]
        if len(segs):
            worst = min(worst, float(segs.min()))
        for s, d in enumerate(segs):
            need = min(clearance, float(ends[s]), float(ends[min(s + 1, len(wp) - 1)]))
            if d < need - TOL or d <= 0.0:
                report.fail("clearance", f"segment {s} comes {d:.6f} mm from the mesh "
                            f"(needs {need:.6f} mm: clearance {clearance:g}, ends "
                            f"{ends[s]:.3f}/{ends[min(s + 1, len(wp) - 1)]:.3f} mm)", k,
                            segment=s, distance=float(d), required=need,
                            start=wp[s].tolist(), end=wp[min(s + 1, len(wp) - 1)].tolist())
    report.checked["clearance"] = clearance
    report.checked["min_distance"] = worst if math.isfinite(worst) else None
    report.checked["triangles"] = work.n_triangles


def _counts(items: list[str]) -> dict[str, int]:
    return {k: len(list(g)) for k, g in itertools.groupby(sorted(items))}


def _close(a: float, b: float) -> bool:
    return math.isfinite(a) and abs(a - b) <= RTOL * max(abs(a), abs(b), 1e-3)
