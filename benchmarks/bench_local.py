"""Local planners on the paper scene: every registered planner on the same legs, and OMPL
(RRTConnect + path simplification, RRT* for 1 s) side by side with the same exact motion rule.

For each planner: the 3 -> 7 length (the paper's query), and over all legs (the 105 joint pairs
by default) the median / mean / max planning time per leg and the mean length relative to the
default planner. Deterministic planners are timed as the median of ``--repeat`` runs per leg
after a warm-up query (caches filled: JIT, motion index, move memo); the default planner's
first query on a fresh environment is reported separately ("cold"). Stochastic planners run
once per leg with a per-leg seed. OMPL runs in the same process with a Python validity checker
(state: exact point distance >= clearance) and a motion validator that calls our exact segment
rule (:func:`weldpath.environment.motion.segment_acceptable`), so both sides obey the same rule.

Run: ``python benchmarks/bench_local.py [--legs N] [--repeat 3] [--rrtstar-legs 30]``; writes
the "local" section of BENCHMARKS.md (``--no-write`` only prints). Needs the ``bench`` extra
(``ompl``) for the OMPL rows; they are skipped with a note otherwise.
"""

from __future__ import annotations

import argparse
import itertools
import logging
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._report import markdown_table, update_section

START, GOAL = "3", "7"


def scene_env() -> tuple[Any, str]:
    """The paper scene if available, else a synthetic stand-in (a pillar and a plate)."""
    from weldpath.environment import build_environment
    from weldpath.inputs import load_workpiece, read_joints

    try:
        from weldpath.scenes import get_scene

        scene = get_scene("paper")
        return build_environment(
            load_workpiece(list(scene.meshes)), read_joints(scene.joints)
        ), "paper"
    except Exception as exc:  # scenes missing: fall back, and say so in the report
        logging.warning("paper scene unavailable (%s): using a synthetic scene", exc)
        import trimesh

        from weldpath.inputs import Joint, Workpiece

        box = trimesh.creation.box(extents=(40.0, 40.0, 200.0))
        work = Workpiece.from_triangles(box.triangles, "pillar")
        joints = [
            Joint(str(i + 1), np.array([60.0 * np.cos(t), 60.0 * np.sin(t), 0.0]))
            for i, t in enumerate(np.linspace(0, 2 * np.pi, 15, endpoint=False))
        ]
        return build_environment(work, joints), "synthetic pillar"


def legs_of(env: Any, n_legs: int | None) -> list[tuple[int, int]]:
    pairs = list(itertools.combinations(range(len(env.virtual)), 2))
    first = (env.joint_index(START), env.joint_index(GOAL))
    if n_legs is not None and n_legs < len(pairs):
        step = len(pairs) / n_legs
        pairs = [pairs[int(i * step)] for i in range(n_legs)]
    if first in pairs:
        pairs.remove(first)
    return [first, *pairs]  # the paper's query first


def run_planners(env: Any, legs: list[tuple[int, int]], repeat: int) -> dict[str, dict]:
    from weldpath.local import PLANNERS, plan_path

    out: dict[str, dict] = {}
    for name, spec in PLANNERS.items():
        a, b = env.virtual[legs[0][0]].position, env.virtual[legs[0][1]].position
        plan_path(env, a, b, name, rng=np.random.default_rng(0))  # warm-up
        lengths, times, found = [], [], 0
        for k, (i, j) in enumerate(legs):
            a, b = env.virtual[i].position, env.virtual[j].position
            runs = []
            for r in range(1 if spec.stochastic else repeat):
                res = plan_path(env, a, b, name, rng=np.random.default_rng(1000 * k + r))
                runs.append(res)
            res = runs[-1]
            found += res.found
            lengths.append(res.length)
            times.append(statistics.median(x.time_s for x in runs))
        out[name] = {
            "lengths": np.array(lengths),
            "times": np.array(times),
            "found": found,
            "stochastic": spec.stochastic,
        }
        logging.info("%s done", name)
    return out


def cold_default(legs: list[tuple[int, int]]) -> float:
    """First query of the default planner on a freshly built environment (JIT warm)."""
    from weldpath.local import plan_path

    env, _ = scene_env()
    i, j = legs[0]
    return plan_path(env, env.virtual[i].position, env.virtual[j].position).time_s


class _Ompl:
    """OMPL with our validity and exact motion rule."""

    def __init__(self, env: Any) -> None:
        from ompl import base as ob
        from ompl import util as ou

        from weldpath.environment.clearance import point_min_dist2
        from weldpath.environment.motion import motion_index, segment_acceptable

        ou.setLogLevel(ou.LOG_ERROR)
        ou.RNG.setSeed(1)  # once, before any sampling (OMPL refuses later changes)
        self.ob, self.ou = ob, ou
        mesh = motion_index(env.checker, env.clearance, env.grid.cell).mesh
        clearance = float(env.clearance)
        lim2 = (clearance - 1e-9) ** 2
        g = env.grid
        space = ob.RealVectorStateSpace(3)
        bounds = ob.RealVectorBounds(3)
        lo, hi = g.origin - g.cell / 2, g.upper + g.cell / 2
        for ax in range(3):
            bounds.setLow(ax, float(lo[ax]))
            bounds.setHigh(ax, float(hi[ax]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)

        def point(s: Any) -> np.ndarray:
            return np.array([s[0], s[1], s[2]])

        class Validity(ob.StateValidityChecker):
            def isValid(self, s: Any) -> bool:
                return point_min_dist2(point(s), mesh) >= lim2

        class Motion(ob.MotionValidator):
            def checkMotion(self, s1: Any, s2: Any) -> bool:
                return bool(segment_acceptable(point(s1), point(s2), clearance, mesh))

        self._keep = (Validity(si), Motion(si))  # keep the Python objects alive
        si.setStateValidityChecker(self._keep[0])
        si.setMotionValidator(self._keep[1])
        si.setup()
        self.si, self.space = si, space

    def solve(
        self, a: np.ndarray, b: np.ndarray, planner: str, budget: float
    ) -> tuple[float, float, np.ndarray]:
        from ompl import geometric as og

        ob, si = self.ob, self.si
        pdef = ob.ProblemDefinition(si)
        s, g = si.allocState(), si.allocState()
        for ax in range(3):
            s[ax], g[ax] = float(a[ax]), float(b[ax])
        pdef.setStartAndGoalStates(s, g)
        t0 = time.perf_counter()
        if planner == "rrtconnect":
            p = og.RRTConnect(si)
        else:
            pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
            p = og.RRTstar(si)
        p.setProblemDefinition(pdef)
        p.setup()
        solved = p.solve(budget)
        if not solved or not pdef.hasExactSolution():
            return float("inf"), time.perf_counter() - t0, np.empty((0, 3))
        path = pdef.getSolutionPath()
        if planner == "rrtconnect":
            og.PathSimplifier(si).simplifyMax(path)
        elapsed = time.perf_counter() - t0
        pts = np.array([[st[0], st[1], st[2]] for st in path.getStates()])
        return float(path.length()), elapsed, pts


def run_ompl(env: Any, legs: list[tuple[int, int]], rrtstar_legs: int) -> dict[str, dict] | str:
    try:
        import ompl  # noqa: F401
    except ImportError as exc:
        return f"OMPL not importable ({exc}); install the bench extra: pip install ompl"
    from weldpath.environment.motion import segments_acceptable

    om = _Ompl(env)
    out: dict[str, dict] = {}
    star_step = max(1, len(legs) // max(rrtstar_legs, 1))
    for name, budget, subset in (
        ("rrtconnect", 5.0, legs),
        ("rrtstar", 1.0, legs[::star_step][:rrtstar_legs]),
    ):
        lengths, times, bad = [], [], 0
        for i, j in subset:
            a, b = env.virtual[i].position, env.virtual[j].position
            length, elapsed, pts = om.solve(a, b, name, budget)
            if len(pts) and not segments_acceptable(pts, env.clearance, env.checker).all():
                bad += 1
            lengths.append(length)
            times.append(elapsed)
        out[name] = {
            "legs": subset,
            "lengths": np.array(lengths),
            "times": np.array(times),
            "bad": bad,
        }
        logging.info("OMPL %s done", name)
    return out


def report(
    scene: str,
    legs: list[tuple[int, int]],
    res: dict[str, dict],
    cold: float,
    ompl: dict[str, dict] | str,
    env: Any,
) -> str:
    from weldpath.local import DEFAULT_PLANNER

    ref = res[DEFAULT_PLANNER]
    straight = np.array(
        [np.linalg.norm(env.virtual[i].position - env.virtual[j].position) for i, j in legs]
    )
    rows = []
    for name, r in res.items():
        ok = np.isfinite(r["lengths"]) & np.isfinite(ref["lengths"])
        ratio = r["lengths"][ok] / ref["lengths"][ok]
        tag = " (default)" if name == DEFAULT_PLANNER else ""
        rows.append(
            [
                f"{name}{tag}",
                f"{r['lengths'][0]:.2f}",
                f"{r['found']}/{len(legs)}",
                f"{1e3 * np.median(r['times']):.2f}",
                f"{1e3 * np.mean(r['times']):.2f}",
                f"{1e3 * np.max(r['times']):.1f}",
                f"{np.mean(ratio):.4f}" if ratio.size else "-",
                f"{np.mean(r['lengths'][ok] / straight[ok]):.4f}" if ok.any() else "-",
            ]
        )
    i, j = legs[0]
    body = [
        f"Scene: {scene}, grid {env.grid.shape[0]} x {env.grid.shape[1]} x "
        f"{env.grid.shape[2]} cells of {env.grid.cell:g} mm, clearance {env.clearance:g} mm, "
        f"{env.workpiece.n_triangles if env.workpiece else 0} triangles; {len(legs)} legs "
        f"(joint pairs between virtual joints, first {env.ids[i]} -> {env.ids[j]}); "
        "time = planning time per leg (deterministic planners: median of repeats after "
        "a warm-up query; stochastic ones: one seeded run per leg with the default "
        "parameters, Table 2 for ACO).",
        "",
        markdown_table(
            [
                "planner",
                f"{START}->{GOAL} length mm",
                "found",
                "median ms/leg",
                "mean ms/leg",
                "max ms/leg",
                "mean length / default",
                "mean length / straight line",
            ],
            rows,
        ),
        "",
        f"Default planner ({DEFAULT_PLANNER}) first query on a fresh environment (motion "
        f"index, move memo and work arrays built in that query; JIT warm): "
        f"{1e3 * cold:.1f} ms.",
        "",
    ]
    if isinstance(ompl, str):
        body.append(f"OMPL skipped: {ompl}.")
    else:
        orow = []
        index = {leg: n for n, leg in enumerate(legs)}
        for name, r in ompl.items():
            sel = [index[leg] for leg in r["legs"]]
            ok = np.isfinite(r["lengths"]) & np.isfinite(ref["lengths"][sel])
            lr = r["lengths"][ok] / ref["lengths"][sel][ok]
            tr = r["times"][ok] / ref["times"][sel][ok]
            label = "RRTConnect + simplifyMax" if name == "rrtconnect" else "RRT* (1 s)"
            first = f"{r['lengths'][0]:.2f}" if r["legs"][0] == legs[0] else "-"
            orow.append(
                [
                    label,
                    f"{int(ok.sum())}/{len(sel)}",
                    first,
                    f"{np.median(lr):.4f}",
                    f"{np.mean(lr):.4f}",
                    f"{np.max(lr):.4f}",
                    f"{1e3 * np.median(r['times']):.1f}",
                    f"{np.median(tr):.1f}",
                    str(r["bad"]),
                ]
            )
        body += [
            "OMPL 2.x in the same process, same legs, same exact motion rule (Python "
            "callbacks: state = exact point distance >= clearance, motion = our segment "
            "rule). Ratios are per leg against the default planner, then summarised.",
            "",
            markdown_table(
                [
                    "OMPL planner",
                    "solved",
                    f"{START}->{GOAL} length mm",
                    "median length ratio",
                    "mean length ratio",
                    "worst length ratio",
                    "median ms/leg",
                    "median time ratio",
                    "paths failing our rule",
                ],
                orow,
            ),
        ]
    return "\n".join(body)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--legs", type=int, default=None, help="legs to use (default: all pairs)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rrtstar-legs", type=int, default=30)
    ap.add_argument("--no-ompl", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="bench_local: %(message)s")
    env, scene = scene_env()
    legs = legs_of(env, args.legs)
    res = run_planners(env, legs, args.repeat)
    cold = cold_default(legs)
    ompl = "disabled with --no-ompl" if args.no_ompl else run_ompl(env, legs, args.rrtstar_legs)
    body = report(scene, legs, res, cold, ompl, env)
    print(body)
    if not args.no_write:
        update_section("local", "Local planners", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
