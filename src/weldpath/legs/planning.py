"""Planning legs: one leg, and batches of legs in this process or over a pool of workers.

* **Straight first** (``LegParams.straight_first``, default on): if the straight segment
  between the two points keeps the clearance (exact segment-vs-triangle test), it *is* the
  shortest possible leg and the planner is not run.
* **Parallel batches**: legs are planned in batches over a process pool (the environment is
  shipped once per worker by the pool initializer), serially when there are few, or on any
  :class:`concurrent.futures.Executor` the caller passes (a Dask executor gets the environment
  once per job, :mod:`weldpath.distributed`).
* **The disk cache** (:mod:`weldpath.legs.cache`): legs are keyed by their end points inside a
  context (mesh, grid, planner, parameters, seed, code), so re-sequencing a job plans nothing.
  Legs finished before an interruption (Ctrl-C) are cached too.

Each leg's random generator is spawned from the plan seed and the leg's two end points, so the
result depends neither on the number of workers nor on the order of the joints.
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import math
import os
import signal
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from weldpath.environment import Environment
from weldpath.legs.cache import LegCache, cache_dir, canonical, context_key, leg_key
from weldpath.legs.estimate import sharpen_estimates
from weldpath.legs.matrix import LegMatrix, LegRound, Pair, PlannedLeg, straight_matrix
from weldpath.legs.params import LegParams
from weldpath.legs.verify import leg_problem
from weldpath.local import PLANNERS, PathStatus, polyline_length
from weldpath.util.pool import pool_context, stop_pool

log = logging.getLogger(__name__)

Ends = tuple[np.ndarray, np.ndarray]


def leg_rng(seed: int, a: np.ndarray, b: np.ndarray) -> np.random.Generator:
    """The generator of the leg between ``a`` and ``b``: spawned from the plan seed and the
    two end points, so it is the same however the legs are batched or the joints ordered."""
    digest = hashlib.sha256(np.concatenate([a, b]).astype(np.float64).tobytes()).digest()
    words = [int.from_bytes(digest[k : k + 4], "little") for k in range(0, 16, 4)]
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=tuple(words)))


def straight_is_clear(env: Environment, a: np.ndarray, b: np.ndarray) -> bool:
    """True if segment ``ab`` passes the planners' exact segment rule
    (:func:`weldpath.environment.motion.segment_acceptable_in`): it keeps the clearance, or at
    least the distance of its closer end, and never touches the mesh."""
    from weldpath.environment.motion import segment_acceptable_in

    return segment_acceptable_in(env, a, b)


def plan_leg(
    env: Environment | None,
    a: np.ndarray,
    b: np.ndarray,
    planner: str,
    planner_params: Any,
    seed: int,
    straight_first: bool = True,
) -> PlannedLeg:
    """One leg from ``a`` to ``b``: the straight segment if it keeps the clearance (and
    ``straight_first``), else the planner's path ("capped" when its search budget ran out).
    Without an environment: straight."""
    t0 = time.perf_counter()
    seg = np.stack([a, b])
    if env is None:
        return PlannedLeg(polyline_length(seg), seg, "straight")
    if straight_first and straight_is_clear(env, a, b):
        return PlannedLeg(polyline_length(seg), seg, "straight", 0, time.perf_counter() - t0)
    res = PLANNERS[planner].function(env, a, b, planner_params, leg_rng(seed, a, b))
    if not res.found:
        source = "capped" if res.status is PathStatus.STOPPED else "none"
        return PlannedLeg(
            math.inf, np.empty((0, 3)), source, res.iterations, time.perf_counter() - t0
        )
    pts = np.asarray(res.waypoints, dtype=np.float64).reshape(-1, 3)
    return PlannedLeg(float(res.length), pts, "planner", res.iterations, time.perf_counter() - t0)


@dataclass(frozen=True)
class LegJob:
    """What every round of leg planning in one run shares: the environment, the planner and
    its parameters, the seed, the leg settings and where the batches run. Lazy rounds, bound
    rounds and the isolated-joint check each plan a few more pairs with :meth:`more`."""

    env: Environment | None
    planner: str
    planner_params: Any
    seed: int
    params: LegParams
    executor: Executor | None = None
    progress: bool = False

    def more(self, legs: LegMatrix, pairs: Iterable[Pair] | None, label: str = "legs") -> LegMatrix:
        """``legs`` with ``pairs`` (``None``: all pairs) planned too; the estimates round a
        leg that came out much longer than estimated are raised
        (:func:`~weldpath.legs.estimate.sharpen_estimates`)."""
        pairs = None if pairs is None else [(min(p), max(p)) for p in pairs]
        out = plan_legs(
            self.env,
            legs.points,
            legs.ids,
            self.planner,
            self.planner_params,
            self.seed,
            self.params,
            pairs=pairs,
            base=legs,
            executor=self.executor,
            progress=self.progress,
            label=label,
        )
        if pairs is not None and out.estimate is not None:
            sharpen_estimates(out, sorted(set(pairs)))
        return out


def plan_legs(
    env: Environment | None,
    points: np.ndarray,
    ids: Sequence[str],
    planner: str,
    planner_params: Any,
    seed: int,
    params: LegParams,
    pairs: Iterable[Pair] | None = None,
    base: LegMatrix | None = None,
    executor: Executor | None = None,
    progress: bool = False,
    label: str = "legs",
) -> LegMatrix:
    """Plan the legs between ``points`` (n, 3): all pairs, or only ``pairs`` on top of ``base``.

    Without an environment (no mesh) every leg is the straight segment. Cached legs are read
    from and new legs written to the disk cache when ``params.cache``. ``executor``: any
    :class:`concurrent.futures.Executor` to run the batches on (the environment then travels
    with every batch, except to an executor with ``ship_environment``, such as a Dask
    executor, which sends it once); default a process pool of ``params.workers``. ``label``
    names the progress bar (e.g. the lazy round).
    """
    t0 = time.perf_counter()
    legs = base if base is not None else straight_matrix(points, ids)
    if env is None:  # no mesh: every leg is its straight segment, all of them at once
        legs.exact[:] = True
        every = legs.n * (legs.n - 1) // 2
        legs.stats = dataclasses.replace(
            legs.stats, legs=every, straight=every, time_s=time.perf_counter() - t0
        )
        return legs
    n = legs.n
    wanted = legs.unplanned(
        pairs if pairs is not None else ((i, j) for i in range(n) for j in range(i + 1, n))
    )
    keys = [canonical(legs.points[i], legs.points[j]) for i, j in wanted]
    cache = None
    if params.cache and wanted:
        cache = LegCache.open(
            cache_dir(params.cache_dir),
            context_key(env, planner, planner_params, seed, params.straight_first),
        )
    found: dict[bytes, PlannedLeg] = {}
    todo: list[Ends] = []
    dropped = 0
    for a, b in keys:
        key = leg_key(a, b)
        hit = cache.get(a, b) if cache is not None else None
        if hit is not None and (why := leg_problem(env, a, b, hit)) is not None:
            dropped += 1  # a cache that cannot lie: a failing entry is planned again
            if dropped <= 10:
                log.warning(
                    "leg cache %s: dropping a leg that fails the leg rule (%s); planning it again",
                    cache.path if cache else "",
                    why,
                )
            hit = None
        if hit is not None:
            found[key] = hit
        elif key not in found:
            found[key] = PlannedLeg(math.nan, np.empty((0, 3)), "todo")
            todo.append((a, b))
    if dropped > 10:
        log.warning("leg cache: %d legs dropped in all", dropped)
    n_cached = len(found) - len(todo)
    task = (planner, planner_params, int(seed), params.straight_first)
    done: list[tuple[np.ndarray, np.ndarray, PlannedLeg]] = []
    salvaged: list[tuple[np.ndarray, np.ndarray, PlannedLeg]] = []
    try:
        for (a, b), leg in zip(
            todo, _run(env, todo, task, params, executor, progress, label, salvaged)
        ):
            found[leg_key(a, b)] = leg
            done.append((a, b, leg))
    finally:  # interrupted or not, what was planned is kept
        if cache is not None and (done or salvaged or dropped):
            cache.add(salvaged + done)
            cache.save()
    counts = dict.fromkeys(("straight", "planner", "none", "capped"), 0)
    for (i, j), (a, b) in zip(wanted, keys):
        legs.set_leg(i, j, found[leg_key(a, b)], forward=np.array_equal(a, legs.points[i]))
    for _, _, leg in done:
        counts[leg.source] += 1
    st = legs.stats
    st.legs += len(wanted)
    st.cached += n_cached
    st.straight += counts["straight"]
    st.planned += counts["planner"]
    st.capped += counts["capped"]
    st.planner_time_s += sum(leg.planning_s for _, _, leg in done)
    st.time_s += time.perf_counter() - t0
    st.no_path = float(len(legs.missing_pairs()) - len(legs.capped))
    legs.rounds.append(
        LegRound(
            label,
            len(wanted),
            n_cached,
            counts["straight"],
            counts["planner"],
            counts["none"],
            counts["capped"],
            time.perf_counter() - t0,
        )
    )
    log.info(
        "%s: %d needed, %d from cache, %d straight, %d planned, %d without path, %d capped",
        label,
        len(wanted),
        n_cached,
        counts["straight"],
        counts["planner"],
        counts["none"],
        counts["capped"],
    )
    return legs


# -- planning in this process or on workers --------------------------------------------------

_WORKER_ENV: Environment | None = None


def _init_worker(env: Environment | None) -> None:
    """Pool initializer: keep the environment; Ctrl-C is the parent's to handle."""
    global _WORKER_ENV
    _WORKER_ENV = env
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _plan_batch(batch: list[Ends], task: tuple, env: Environment | None = None) -> list[PlannedLeg]:
    env = env if env is not None else _WORKER_ENV
    planner, pparams, seed, straight_first = task
    return [plan_leg(env, a, b, planner, pparams, seed, straight_first) for a, b in batch]


def _run(
    env: Environment,
    todo: list[Ends],
    task: tuple,
    params: LegParams,
    executor: Executor | None,
    progress: bool,
    label: str,
    salvaged: list[tuple[np.ndarray, np.ndarray, PlannedLeg]] | None = None,
) -> Iterator[PlannedLeg]:
    """Plan ``todo`` serially or in batches on a pool; yields the legs in input order.

    On an interruption the pool's pending batches are cancelled and its workers stopped
    before the exception goes on; the legs of batches that had finished out of order are put
    in ``salvaged`` (the caller caches them with what was yielded)."""
    from tqdm import tqdm

    from weldpath.distributed import as_leg_executor

    bar = tqdm(
        total=len(todo),
        unit="leg",
        desc=label,
        file=sys.stderr,
        leave=False,
        disable=not (progress and sys.stderr.isatty()),
    )
    executor = as_leg_executor(executor)  # a Dask executor ships the environment once
    workers = getattr(executor, "workers", None) or params.workers or os.cpu_count() or 1
    try:
        if not todo or (executor is None and (workers == 1 or len(todo) < params.serial_below)):
            for a, b in todo:
                yield plan_leg(env, a, b, *task)
                bar.update(1)
            return
        size = params.batch_size or max(1, min(256, math.ceil(len(todo) / (4 * workers))))
        batches = [todo[k : k + size] for k in range(0, len(todo), size)]
        own = executor is None
        pool = executor or ProcessPoolExecutor(
            max_workers=min(workers, len(batches)),
            mp_context=pool_context(),
            initializer=_init_worker,
            initargs=(env,),
        )
        futures: list[Future] = []
        taken = 0
        try:
            env_arg = None if own else _environment_for(pool, env)
            futures = [pool.submit(_plan_batch, bt, task, env_arg) for bt in batches]
            for fut in futures:
                part = fut.result()
                yield from part
                taken += 1
                bar.update(len(part))
        except BaseException:
            if salvaged is not None:
                salvaged += _finished(batches[taken:], futures[taken:])
            if own:  # (no cancel(): the pool would then fail setting BrokenProcessPool on
                stop_pool(pool)  # cancelled futures, a traceback from its manager thread)
            else:
                for fut in futures:
                    fut.cancel()
            raise
        finally:
            if own:
                pool.shutdown(wait=True, cancel_futures=True)
    finally:
        bar.close()


def _environment_for(executor: Executor, env: Environment) -> Any:
    """What a caller's executor passes its batches as the environment: the handle of its
    ``ship_environment(env)`` when it has one (sent once per job, e.g. a Dask broadcast,
    :mod:`weldpath.distributed.executor`), else the environment itself (sent every batch)."""
    ship = getattr(executor, "ship_environment", None)
    return ship(env) if ship is not None else env


def _finished(
    batches: list[list[Ends]], futures: list[Future]
) -> list[tuple[np.ndarray, np.ndarray, PlannedLeg]]:
    """The legs of those ``futures`` that finished without error (their ``batches``)."""
    out = []
    for batch, fut in zip(batches, futures):
        if fut.done() and not fut.cancelled() and fut.exception(timeout=0) is None:
            out += [(a, b, leg) for (a, b), leg in zip(batch, fut.result())]
    return out
