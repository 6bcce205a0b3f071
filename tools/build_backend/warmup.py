"""What the build runs to compile the kernels it ships (tools/build_backend/weldpath_build.py).

Run with weldpath importable (``PYTHONPATH=src``) and ``NUMBA_CACHE_DIR`` set; writes nothing
else than into ``--out``. Numba compiles one specialisation per argument types, so these jobs
call the kernels with the types real jobs do:

1. ``weldpath demo`` on the paper scene the way a car body is planned: the clearance rule
   (``grid.rule=distance``), lazy legs with coarse estimates (``legs.mode=neighbours``) and the
   sequencer that does not prove optimality (``sequence.max_exact=2``: ILS, the 1-tree bound,
   the relaxed bounds). Its kernels include every kernel of the plain ``weldpath demo``
   (measured: none of the 158 it compiles is missing).
2. The two kernels only a car body reaches: the coarse level's Dijkstra and the escape flood
   of the lower bound (its pairs need sheets welded on both sides), called on the paper
   scene's environment.

``--part sequencing`` compiles the sequencing kernels alone, on random matrices (the same
argument types), so that a second process can compile them while ``--part plan`` builds the
grid and plans legs: on 2 cores the two run side by side. ``--after FILE`` makes the plan wait
for FILE before its first sequencing problem, so no two processes ever write one kernel's cache
index at once (what they would both compile is compiled by one).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np


def sequencing() -> None:
    """Every sequencer, the lower bound and the route length on random problems, open and
    closed, with and without a start (the pipeline's calls, Euclidean lengths)."""
    from scipy.spatial.distance import cdist

    from weldpath.sequencing.base import SequenceProblem
    from weldpath.sequencing.bound import lower_bound
    from weldpath.sequencing.registry import solve_sequence

    rng = np.random.default_rng(0)
    for n, names in ((12, ("exact", "auto", "pso", "ils")), (40, ("auto", "ils", "pso"))):
        pts = rng.uniform(0.0, 1000.0, (n, 3))
        ids = tuple(f"j{i}" for i in range(n))
        for closed, start in ((False, 0), (False, None), (True, None)):
            problem = SequenceProblem(cdist(pts, pts), ids, start=start, closed=closed)
            for name in names:
                solve_sequence(problem, name, rng=1)
            lower_bound(problem, method="1-tree")


def wait_before_sequencing(flag: Path, timeout_s: float = 900.0) -> None:
    """Make the first :class:`SequenceProblem` of this process wait until ``flag`` exists."""
    from weldpath.sequencing import base

    original = base.SequenceProblem.__post_init__
    waited = [False]

    def post_init(self: object) -> None:
        if not waited[0]:
            waited[0] = True
            end = time.monotonic() + timeout_s
            while not flag.exists() and time.monotonic() < end:
                time.sleep(0.2)
        original(self)  # type: ignore[arg-type]

    base.SequenceProblem.__post_init__ = post_init  # type: ignore[method-assign]


def plan(out: Path) -> int:
    from weldpath.cli.main import main as cli

    demo = ["demo", "--workers", "1", "--no-cache", "--no-figures", "--no-progress"]
    sets = ("grid.rule=distance", "sequence.max_exact=2", "legs.mode=neighbours")
    code = cli([*demo, *(a for s in sets for a in ("--set", s)), "--out", str(out)])
    if code != 0:
        return code

    from weldpath.environment import EnvironmentParams, build_environment
    from weldpath.environment.relaxed import RelaxedSpace
    from weldpath.inputs import load_workpiece, read_joints
    from weldpath.scenes import get_scene

    scene = get_scene("paper")
    env = build_environment(
        load_workpiece([str(m) for m in scene.meshes]),
        read_joints(str(scene.joints)),
        EnvironmentParams(),
    )
    if env.coarse is not None:
        env.coarse.distances(np.array([0]))
    space = RelaxedSpace(env.grid, env.checker.triangles, env.params.max_snap * env.grid.cell)
    space.prepare()
    pts = np.array([v.position for v in env.virtual], dtype=np.float64)
    far = np.argsort(-np.linalg.norm(pts - pts[0], axis=1))[:3]
    space.escape(pts[0], None, pts[far], [None] * len(far), 200.0)
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--part", choices=("plan", "sequencing"), default="plan")
    ap.add_argument("--out", type=Path, help="a folder for the demo's files (--part plan)")
    ap.add_argument("--after", type=Path, help="wait for this file before sequencing")
    ap.add_argument("--done", type=Path, help="create this file when finished")
    args = ap.parse_args()
    if args.part == "sequencing":
        sequencing()
        code = 0
    else:
        if args.out is None:
            ap.error("--part plan needs --out")
        if args.after is not None:
            wait_before_sequencing(args.after)
        code = plan(args.out)
    if args.done is not None and code == 0:
        args.done.write_text("")
    return code


if __name__ == "__main__":
    sys.exit(main())
