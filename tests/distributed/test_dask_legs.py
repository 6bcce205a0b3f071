"""Legs on a Dask cluster: the same plan as in one process and on a process pool, the
environment sent once per job, retries and lost workers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import weldpath
from tests.distributed.conftest import strip_timings
from weldpath.distributed import as_leg_executor, is_dask_executor
from weldpath.distributed.executor import DaskLegExecutor
from weldpath.outputs.plan_file import plan_to_dict
from weldpath.scenes import get_scene


def _job(scene: str = "fixture", **options: Any) -> dict[str, Any]:
    s = get_scene(scene)
    return {"meshes": list(s.meshes), "joints": s.joints, "cache": False, **options}


def test_same_plan_on_one_process_a_pool_and_dask(dask_client: Any) -> None:
    kw = _job(mode="all")
    serial = weldpath.plan(workers=1, **kw)
    pool = weldpath.plan(workers=2, serial_below=1, **kw)
    dask = weldpath.plan(executor=dask_client.get_executor(), **kw)
    assert serial.statistics.legs.planned > 0
    ref = strip_timings(plan_to_dict(serial))
    assert strip_timings(plan_to_dict(pool)) == ref
    assert strip_timings(plan_to_dict(dask)) == ref


def test_environment_goes_to_the_workers_once_per_job(dask_client: Any) -> None:
    ex = DaskLegExecutor(dask_client)
    plan = weldpath.plan(executor=ex, **_job("paper", mode="neighbours", neighbours=2))
    assert (plan.statistics.legs.lazy_rounds or 0) >= 2  # several plan_legs calls ...
    assert ex.stats["scatters"] == 1  # ... one transfer
    assert ex.stats["tasks"] >= 2


def test_a_client_executor_is_wrapped_once(dask_client: Any) -> None:
    cf = dask_client.get_executor()
    assert is_dask_executor(cf) and is_dask_executor(dask_client)
    assert as_leg_executor(cf) is as_leg_executor(cf)
    assert isinstance(as_leg_executor(dask_client), DaskLegExecutor)
    assert as_leg_executor(None) is None


#: Helpers that run on the workers. They are compiled into a module the workers cannot import,
#: so cloudpickle ships them by value (the test module itself is not importable there).
_HELPERS = """
import os
from pathlib import Path


def fail_once(marker):
    if not os.path.exists(marker):
        Path(marker).write_text("failed")
        raise RuntimeError("first attempt fails")
    return "ok"


def die_once_with(marker, env):
    if not os.path.exists(marker):
        Path(marker).write_text("died")
        os._exit(1)  # the worker process is lost, as on a machine crash
    return len(env.joints)
"""
_NS: dict[str, Any] = {"__name__": "weldpath_test_helpers_not_importable"}
exec(compile(_HELPERS, "<worker helpers>", "exec"), _NS)


def test_a_failing_task_is_retried(dask_client: Any, tmp_path: Path) -> None:
    ex = DaskLegExecutor(dask_client, retries=2)
    assert ex.submit(_NS["fail_once"], str(tmp_path / "m")).result(timeout=60) == "ok"


def test_a_lost_worker_loses_neither_the_job_nor_the_broadcast_environment(
    dask_client: Any, tmp_path: Path
) -> None:
    """A worker process dies (``os._exit``, as on a machine crash) while it runs a task that
    needs the broadcast environment: the task runs again on the other worker and returns,
    the environment is not sent again, and the nanny restarts the worker. (One worker lost
    for both: each restart costs a worker's start-up.)"""
    from weldpath.environment import build_environment
    from weldpath.inputs import load_workpiece, read_joints

    s = get_scene("paper")
    env = build_environment(load_workpiece(list(s.meshes)), read_joints(s.joints))
    dask_client.wait_for_workers(2, timeout=60)
    ex = DaskLegExecutor(dask_client)
    handle = ex.ship_environment(env)
    # a copy on both workers, and Dask's memory manager, which would drop all replicas but one
    # (every 2 s by default), not running: weldpath's local cluster turns it off. (Asked of the
    # scheduler, not waited out: the test slept 3 s for it.)
    assert len(dask_client.who_has([handle])[handle.key]) == 2
    assert dask_client.amm.running() is False
    fut = ex.submit(_NS["die_once_with"], str(tmp_path / "m"), handle)
    assert fut.result(timeout=120) == len(env.joints)
    assert (tmp_path / "m").read_text() == "died"  # (a worker was lost: the task ran twice)
    assert ex.ship_environment(env) is handle and ex.stats["scatters"] == 1
    dask_client.wait_for_workers(2, timeout=60)
