"""Joint-space planning: weldpath's RRT-Connect against OMPL's RRTConnect on the same problem.

The toy joint space of tests/robot/test_motion.py: six joints in [-pi, pi], a wall across
joint 1 (|q1| < 0.2) with one hole (|q2|, |q3| < 0.2); start and goal on either side, away
from the hole. Both planners get the same exact segment test (the part of a segment inside
the wall's slab must lie in the convex hole), OMPL through a Python ``MotionValidator``, and
the same step (range) of 0.1 rad. weldpath: RRT-Connect then its shortcut pass (100 random
shortcuts + the final greedy pass); OMPL: ``RRTConnect`` then ``SimpleSetup.simplifySolution``
(its default: reduce vertices, shortcuts, B-spline smoothing, collapse). Per seed one query;
medians over the solved queries, of planning time (search only), total time (search + shortcut
/ simplification) and path length in rad.

With ``--arm`` (one run each, slow): the arm's joint-space legs of whole plans on a flange
(a flange out of a box section, 1.2 m long, 25 welds 48 mm apart along it, as in the arm's
tests but longer: 60 mm wide for the point torch, whose body clears the section's wall 30 mm
from the welds, and 25 mm for the C-gun), the KUKA KR 210 at ``-1400,0,-600,0`` with the
point torch and with the C-gun: legs the TCP guide proves, legs that need RRT-Connect,
unproven legs, and the legs stage's time.

With ``--arm-rrt`` (only this part; its own section "arm-rrt"): both planners on the same
arm problem: the KR 210 swinging axis 1 from -0.6 to 0.6 rad (the others at -1.2, 1.4, 0,
0.6, 0) past a 250 mm block of metal where its wrist would pass, validity the legs' own
(joint limits, ``ArmScene`` and its proven segment test), 5 seeds each.

With ``--biw`` (only this part; its own section "arm-biw"; slow, one run): one robot's share
of a car body, the issue's target (joint-space legs for one robot's 150 welds on biw in at
most 5 minutes): the biw scene with ``--welds`` welds (default 2200, seed 0), the KR 210 with
the point torch at the fixed base ``--base`` (default ``2406.25,2093.75,6.25,-87.18``, where
``weldpath demo --scene biw --robot kr210`` places it; a fixed base, so no placement search),
``skip_unreachable``: the welds it serves, its legs proven (guided, RRT-Connect) and unproven,
the legs stage's seconds, RRT-Connect's, and ``weldpath check``'s axes-path proof of every
leg (:func:`weldpath.check.arm.check_axes_path`) with the rows it checks.

Run: ``python benchmarks/bench_arm_legs.py`` (``--no-write``: print only, ``--seeds N``);
writes the "arm-legs" section of BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import markdown_table, update_section

LOWER, UPPER = np.full(6, -math.pi), np.full(6, math.pi)
HOLE = 0.2
START = np.array([-1.0, 1.0, 1.0, 0.3, -0.2, 0.5])
GOAL = np.array([1.0, -1.0, 1.2, -0.4, 0.1, -0.6])
STEP = 0.1
BUDGET_S = 10.0


def blocked(q: np.ndarray) -> np.ndarray:
    q = np.atleast_2d(q)
    return np.asarray(
        (np.abs(q[:, 0]) < 0.2) & ~((np.abs(q[:, 1]) < HOLE) & (np.abs(q[:, 2]) < HOLE))
    )


class Toy:
    """The exact toy validity (as in the tests), counting segment checks."""

    def __init__(self) -> None:
        self.segments = 0

    def valid(self, qs: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(qs)
        return np.asarray(np.all((q >= LOWER) & (q <= UPPER), axis=1) & ~blocked(q))

    def valid_segment(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        self.segments += 1
        if not self.valid(np.array([q0, q1])).all():
            return False
        d = q1[0] - q0[0]
        if abs(d) < 1e-15:
            return bool(abs(q0[0]) >= 0.2 or not blocked(q0)[0])
        ta, tb = sorted(((-0.2 - q0[0]) / d, (0.2 - q0[0]) / d))
        ta, tb = max(ta, 0.0), min(tb, 1.0)
        if ta >= tb:
            return True
        ends = q0 + np.array([[ta], [tb]]) * (q1 - q0)
        return bool(np.all(np.abs(ends[:, 1:3]) < HOLE - 1e-12))


def run_weldpath(seed: int) -> dict[str, float] | None:
    """The search (no shortcuts), then the shortcut pass on its path, timed apart."""
    from weldpath.robot.motion import RRTParams, rrt_connect, shortcut
    from weldpath.robot.motion.rrt import path_length

    toy = Toy()
    p = RRTParams(step=STEP, iterations=10**6, time_s=BUDGET_S, shortcut_iterations=0)
    rng = np.random.default_rng(seed)
    r = rrt_connect(START, GOAL, LOWER, UPPER, toy, rng, p)
    if not r.success:
        return None
    t1 = time.perf_counter()
    d = RRTParams()
    short = shortcut(r.path, toy, rng, 100, checks=d.shortcut_checks, patience=d.shortcut_patience)
    total = r.seconds + time.perf_counter() - t1
    return {"search": r.seconds, "total": total, "raw": r.raw_length,
            "length": path_length(short), "checks": toy.segments}  # fmt: skip


def run_ompl(seed: int) -> dict[str, float] | None:
    """OMPL on the toy: the arm query's setup (:func:`_ompl_query`) with the toy's checks."""
    return _ompl_query(START, GOAL, LOWER, UPPER, Toy(), seed, budget_s=BUDGET_S)


def summarise(name: str, runs: list[dict[str, float] | None]) -> list[object]:
    ok = [r for r in runs if r is not None]
    if not ok:
        return [name, f"0/{len(runs)}", "-", "-", "-", "-", "-"]

    def med(k: str) -> float:
        return statistics.median(r[k] for r in ok)

    return [name, f"{len(ok)}/{len(runs)}", f"{1000 * med('search'):.0f}",
            f"{1000 * med('total'):.0f}", f"{med('raw'):.2f}", f"{med('length'):.2f}",
            f"{med('checks'):.0f}"]  # fmt: skip


def _rect(c: tuple[float, float, float], u: tuple[float, float, float],
          v: tuple[float, float, float]) -> np.ndarray:  # fmt: skip
    c_, u_, v_ = (np.array(x, dtype=float) for x in (c, u, v))
    return np.array([c_ - u_ - v_, c_ + u_ - v_, c_ + u_ + v_, c_ - u_ + v_])


def flange(length: float = 600.0, width: float = 25.0, wall: float = 50.0) -> np.ndarray:
    """The flange of the arm's tests (tests/environment/test_gun_access.py), ``2 length`` long."""
    x0, depth = -width / 2, 100.0
    rects = [
        _rect((0.0, 0.0, 0.0), (width / 2, 0, 0), (0, length, 0)),
        _rect((x0, 0.0, 0.0), (0, 0, wall), (0, length, 0)),
        _rect((x0 - depth / 2, 0.0, wall), (depth / 2, 0, 0), (0, length, 0)),
        _rect((x0 - depth / 2, 0.0, -wall), (depth / 2, 0, 0), (0, length, 0)),
        _rect((x0 - depth, 0.0, 0.0), (0, 0, wall), (0, length, 0)),
    ]
    return np.array([t for r in rects for t in (r[[0, 1, 2]], r[[0, 2, 3]])])


def arm_rows() -> tuple[list[str], list[list[object]]]:
    """One plan each with the torch and the C-gun on the long flange (module docstring)."""
    import tempfile

    import trimesh

    import weldpath
    from weldpath.errors import UnreachableJointsError
    from weldpath.inputs import load_workpiece
    from weldpath.legs import LegParams
    from weldpath.pipeline import plan as plan_job
    from weldpath.pipeline.arm import ArmParams
    from weldpath.pipeline.config import PlanParams
    from weldpath.pipeline.gun import GunParams

    folder = Path(tempfile.mkdtemp())
    ys = np.linspace(-576.0, 576.0, 25)
    lines = [f"w{i},0,{y},0,0,0,1" for i, y in enumerate(ys)]
    (folder / "j.csv").write_text("id,x,y,z,nx,ny,nz\n" + "\n".join(lines) + "\n")
    joints = weldpath.read_joints(folder / "j.csv")
    rows = []
    # the flange 60 mm wide for the torch (its body, 15 mm round, clears the box section's wall
    # 30 mm from the welds, as in tests/pipeline/test_arm_plan.py), 25 mm for the C-gun
    for tool, width in (("torch", 60.0), ("c-gun", 25.0)):
        tri = flange(width=width)
        mesh = trimesh.Trimesh(**trimesh.triangles.to_kwargs(tri), process=False)
        mesh.export(folder / f"f{width:g}.stl")
        work = load_workpiece([folder / f"f{width:g}.stl"])
        params = PlanParams(
            legs=LegParams(cache=False),
            arm=ArmParams("kr210", base=(-1400.0, 0.0, -600.0, 0.0)),
            gun=GunParams(tool if tool != "torch" else None),
            skip_unreachable=True,
        )
        t0 = time.perf_counter()
        try:
            p = plan_job(work, joints, params)
        except UnreachableJointsError as exc:  # (every weld: a row saying why)
            reasons = sorted({u.reason for u in exc.unreachable})
            rows.append([tool, 0, 0, "-", "-", "-", "-", "-", "-", f"all {'/'.join(reasons)}"])
            continue
        total = time.perf_counter() - t0
        assert p.statistics.arm is not None and p.statistics.arm.legs is not None
        st = p.statistics.arm.legs
        n = len(p.legs)
        rows.append([tool, len(p.sequence), n, st.guided, st.rrt, st.unproven,
                     f"{st.seconds:.1f}", f"{st.seconds / max(n, 1):.2f}",
                     f"{st.motion_s:.1f}", f"{total:.1f}"])  # fmt: skip
    headers = ["tool", "welds", "legs", "guided", "RRT-Connect", "unproven", "legs stage s",
               "s per leg", "motion s", "plan s"]  # fmt: skip
    return headers, rows


def arm_rrt_rows(seeds: int) -> tuple[list[str], list[list[object]]]:
    """weldpath's RRT-Connect and OMPL's RRTConnect on the same arm query (module docstring)."""
    import trimesh

    from weldpath.inputs.robot import load_robot
    from weldpath.robot.collision import ArmScene
    from weldpath.robot.motion import RRTParams, rrt_connect, shortcut
    from weldpath.robot.motion.legs import GunRule, _ForRRT
    from weldpath.robot.motion.rrt import path_length

    model = load_robot("kr210")
    qa = np.array([-0.6, -1.2, 1.4, 0.0, 0.6, 0.0])
    qb = qa.copy()
    qb[0] = 0.6
    wrist = model.joint_frames((qa + qb) / 2)[4][:3, 3]
    block = trimesh.creation.box(extents=(250.0, 250.0, 250.0))
    block.apply_translation(wrist)
    scene = ArmScene.build(model, np.eye(4), np.asarray(block.triangles))
    assert not _ForRRT(GunRule(scene), model.lower, model.upper).valid_segment(qa, qb)

    class Counted(_ForRRT):
        segments = 0

        def valid_segment(self, q0: np.ndarray, q1: np.ndarray) -> bool:
            self.segments += 1
            return super().valid_segment(q0, q1)

    mine, theirs = [], []
    for seed in range(seeds):
        v = Counted(GunRule(scene), model.lower, model.upper)
        rng = np.random.default_rng(seed)
        p = RRTParams(shortcut_iterations=0, time_s=120.0)
        r = rrt_connect(qa, qb, model.lower, model.upper, v, rng, p)
        if r.success:
            t1 = time.perf_counter()
            d = RRTParams()
            short = shortcut(r.path, v, rng, 100, checks=d.shortcut_checks,
                             patience=d.shortcut_patience)  # fmt: skip
            mine.append({"search": r.seconds, "total": r.seconds + time.perf_counter() - t1,
                         "raw": r.raw_length, "length": path_length(short),
                         "checks": v.segments})  # fmt: skip
        else:
            mine.append(None)
        counted = Counted(GunRule(scene), model.lower, model.upper)
        theirs.append(_ompl_query(qa, qb, model.lower, model.upper, counted, seed))
    headers = ["planner", "solved", "search ms", "search + shortcut ms", "raw length rad",
               "final length rad", "segment checks"]  # fmt: skip
    rows = [summarise("weldpath rrt-connect + shortcut", mine)]
    if theirs:
        rows.append(summarise("OMPL 2.0.1 RRTConnect + simplifySolution", theirs))
    return headers, rows


def _ompl_query(
    qa: np.ndarray,
    qb: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    v: object,
    seed: int,
    budget_s: float = 120.0,
) -> dict[str, float] | None:
    """OMPL's RRTConnect (range ``STEP`` rad) + simplifySolution with ``v``'s checks (its
    ``valid``, ``valid_segment`` and its ``segments`` count), ``budget_s`` for the search."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    space = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    for i in range(6):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(
        lambda s: bool(v.valid(np.array([[s[i] for i in range(6)]]))[0])  # type: ignore[attr-defined]
    )
    si = ss.getSpaceInformation()

    class Motion(ob.MotionValidator):
        def checkMotion(self, a: object, b: object) -> bool:
            q0 = np.array([a[i] for i in range(6)])  # type: ignore[index]
            q1 = np.array([b[i] for i in range(6)])  # type: ignore[index]
            return bool(v.valid_segment(q0, q1))  # type: ignore[attr-defined]

    motion = Motion(si)
    si.setMotionValidator(motion)
    start, goal = space.allocState(), space.allocState()
    for i in range(6):
        start[i], goal[i] = float(qa[i]), float(qb[i])
    ss.setStartAndGoalStates(start, goal)
    planner = og.RRTConnect(si)
    planner.setRange(STEP)
    ss.setPlanner(planner)
    ss.setup()
    t0 = time.perf_counter()
    solved = ss.solve(budget_s)
    search = time.perf_counter() - t0
    if not bool(solved) or not ss.haveExactSolutionPath():
        return None
    raw = ss.getSolutionPath().length()
    t1 = time.perf_counter()
    ss.simplifySolution()
    total = search + time.perf_counter() - t1
    return {"search": search, "total": total, "raw": raw, "length": ss.getSolutionPath().length(),
            "checks": v.segments}  # type: ignore[attr-defined]  # fmt: skip


BIW_BASE = (2406.25, 2093.75, 6.25, -87.18)
#: the same measurements before the legs' budgets and the faster proofs (issue 16), for the
#: record: written under the table
BIW_BEFORE = (
    "\nBefore (commit cc57f80: the shortcut pass unbounded, 20 s of wall time per RRT query, "
    "no broad phase, every constraint measured where a stretch is halved), the same "
    "benchmark, same machine and day:\n\n"
    "| welds in scene | welds served | legs | guided | RRT-Connect | unproven | legs stage s "
    "| RRT s | check s (axes paths) | rows checked | motion s | plan s | load |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    "| 2200 | 208 | 207 | 199 | 6 | 2 | 221.3 | 178.4 | 66.8 | 885 | 181.8 | 326 | 3.5 |\n\n"
    "Before, the 2 unproven legs were RRT queries stopped by their 20 s of wall time (what "
    "they found depended on the load); now every leg is bounded by counts (1500 iterations, "
    "100 shortcut checks) and proven. `weldpath plan` on the 1500-weld biw at the same base "
    "(102 welds served, 101 legs, 3 unproven either way: 2 with the approach or retract "
    "blocked, 1 that RRT-Connect cannot join): legs stage 60 s before, 146 s after with 4000 "
    "iterations (the one failing search ran all of them: 136 s, the reason the default is "
    "now 1500); check 18.8 s before, 15.5 s after (442 rows). The arm tests' flange with "
    "the C-gun (tests/pipeline/test_arm_plan.py, the default `[arm.legs]`; 3 legs joined by "
    "RRT-Connect): legs stage 430 s before (RRT 414 s, nearly all of it the shortcut pass), "
    "13.0 s after (RRT 9.5 s); `weldpath check` 148 s before, 7.3 s after; motion 18.5 s "
    "before, 17.9 s after.\n"
)


def biw_rows(
    welds: int, base: tuple[float, float, float, float], workers: int | None = None
) -> tuple[list[str], list[list[object]]]:
    """One robot's share of the biw scene (module docstring, ``--biw``)."""
    import os
    import tempfile

    import weldpath
    from weldpath.check import CheckReport
    from weldpath.check.arm import check_axes_path
    from weldpath.check.provenance import load_meshes
    from weldpath.inputs import load_workpiece
    from weldpath.pipeline import plan as plan_job
    from weldpath.pipeline.arm import ArmParams
    from weldpath.pipeline.config import PlanParams
    from weldpath.scenes import write_scene

    folder = Path(tempfile.mkdtemp())
    files = [Path(f) for f in write_scene("biw", folder, welds=welds, seed=0)]
    meshes = [f for f in files if f.suffix == ".stl"]
    joints = weldpath.read_joints(next(f for f in files if f.suffix == ".csv"))
    from weldpath.robot.motion.params import ArmLegParams

    arm = ArmParams("kr210", base=base, legs=ArmLegParams(workers=workers))
    params = PlanParams(arm=arm, skip_unreachable=True)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    p = plan_job(load_workpiece(meshes), joints, params)
    total = time.perf_counter() - t0
    path = weldpath.write_plan(p, folder / "out" / "plan.json")
    stored = weldpath.load_plan(path)
    report = CheckReport()
    tri = load_meshes(stored, report)
    t1 = time.perf_counter()
    check_axes_path(stored, tri, report)
    check_s = time.perf_counter() - t1
    assert report.ok, report.failures
    assert p.statistics.arm is not None and p.statistics.arm.legs is not None
    st = p.statistics.arm.legs
    rows_checked = sum(len(leg.axes_path) for leg in stored.legs if leg.axes_path is not None)
    headers = ["workers", "welds in scene", "welds served", "legs", "guided", "RRT-Connect",
               "unproven", "legs stage s", "RRT s", "check s (axes paths)", "rows checked",
               "motion s", "plan s", "load"]  # fmt: skip
    row = [workers or os.cpu_count(), welds, len(p.sequence), len(p.legs), st.guided, st.rrt,
           st.unproven, f"{st.seconds:.1f}", f"{st.rrt_seconds_total:.1f}", f"{check_s:.1f}",
           rows_checked, f"{st.motion_s:.1f}", f"{total:.0f}", f"{load:.1f}"]  # fmt: skip
    return headers, [row]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--arm", action="store_true", help="also whole plans on a flange (slow)")
    ap.add_argument("--arm-rrt", action="store_true", help="only: both planners on an arm query")
    ap.add_argument("--biw", action="store_true", help="only: one robot's share of biw (slow)")
    ap.add_argument("--welds", type=int, default=2200, help="--biw: welds of the scene")
    ap.add_argument("--base", default=",".join(f"{v:g}" for v in BIW_BASE), help="--biw: x,y,z,rz")
    ap.add_argument("--arm-workers", type=int, help="--biw: processes for the legs (default all)")
    args = ap.parse_args()
    if args.biw:
        base = tuple(float(v) for v in args.base.split(","))
        assert len(base) == 4, "--base x,y,z,rz"
        table = markdown_table(*biw_rows(args.welds, base, args.arm_workers))  # type: ignore[arg-type]
        print(table)
        if not args.no_write:
            body = (
                "`python benchmarks/bench_arm_legs.py --biw`: one robot's share of a car body "
                f"(issue 16's target: joint-space legs for one robot's 150 welds on biw in at "
                f"most 5 minutes): the biw scene with {args.welds} welds (seed 0), the KR 210 "
                f"with the point torch at `{args.base}` (where `weldpath demo --scene biw "
                "--robot kr210` places it), the welds it serves; legs stage: the TCP guide, "
                "the proofs on the arm's collision scene and RRT-Connect with its shortcut "
                "pass; check: `weldpath check`'s own proof of every leg's axes_path "
                "(check_axes_path). One run; load: the 1-minute load average at the start "
                "(2 cores shared).\n\n" + table + "\n" + BIW_BEFORE
            )
            update_section("arm-biw", "Robot: joint-space legs on a car body", body)
        return
    if args.arm_rrt:
        table = markdown_table(*arm_rrt_rows(5))
        print(table)
        if not args.no_write:
            body = (
                "`python benchmarks/bench_arm_legs.py --arm-rrt`: weldpath's RRT-Connect and "
                "OMPL's RRTConnect on the same arm query: the KR 210 swinging axis 1 from -0.6 "
                "to 0.6 rad (axes 2-6 at -1.2, 1.4, 0, 0.6, 0 rad) past a 250 mm block where "
                "its wrist would pass; both with the legs' own validity (joint limits, ArmScene "
                "with its proven segment test at 0.5 degree samples), step / range 0.1 rad, 5 "
                "seeds, medians over the solved queries; shortening as in the toy section.\n\n"
                + table
                + "\n"
            )
            update_section("arm-rrt", "Robot: RRT-Connect vs OMPL on an arm query", body)
        return
    mine = [run_weldpath(s) for s in range(args.seeds)]
    try:
        theirs = [run_ompl(s) for s in range(args.seeds)]
    except ImportError:
        theirs = []
        print("ompl is not installed (pip install ompl): weldpath only")
    headers = ["planner", "solved", "search ms", "search + shortcut ms", "raw length rad",
               "final length rad", "segment checks"]  # fmt: skip
    rows = [summarise("weldpath rrt-connect + shortcut", mine)]
    if theirs:
        rows.append(summarise("OMPL 2.0.1 RRTConnect + simplifySolution", theirs))
    table = markdown_table(headers, rows)
    print(table)
    arm_table = ""
    if args.arm:
        arm_table = markdown_table(*arm_rows())
        print(arm_table)
        arm_table = (
            "\n`--arm`: whole plans on a 1.2 m flange (25 welds 48 mm apart; 60 mm wide for "
            "the torch, 25 mm for the C-gun), KR 210 at "
            "`-1400,0,-600,0`; one run each (legs stage: guide, proofs on the arm's collision "
            "scene, RRT-Connect, times).\n\n" + arm_table + "\n"
        )
    if args.no_write:
        return
    body = (
        "`python benchmarks/bench_arm_legs.py`: the toy joint space of tests/robot/test_motion.py "
        f"(6 joints in [-pi, pi], a wall across joint 1 with a {2 * HOLE:g} rad square hole in "
        "joints 2-3), the same exact segment test for both planners (OMPL's through a Python "
        f"MotionValidator), step / range {STEP} rad, {args.seeds} seeds, {BUDGET_S:g} s budget "
        "per query; medians over the solved queries. Search: the trees only; then weldpath's "
        "shortcut pass (100 random shortcuts + the final greedy pass) or OMPL's default "
        "simplification (vertex reduction, shortcuts, B-spline smoothing). Segment checks: "
        "calls of the segment test, search and shortening.\n\n" + table + "\n" + arm_table
    )
    update_section("arm-legs", "Robot: joint-space planning (RRT-Connect vs OMPL)", body)


if __name__ == "__main__":
    main()
