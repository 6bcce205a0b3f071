"""Connect to a Dask scheduler, or start a loopback ``LocalCluster`` on this machine."""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from typing import Any

from weldpath.distributed.deps import require_distributed
from weldpath.errors import ClusterError, ParameterError

log = logging.getLogger(__name__)

#: Seconds to wait for a remote scheduler before giving up.
CONNECT_TIMEOUT_S = 10.0

#: Dask's Active Memory Manager (on by default) drops every replica of scattered data but one
#: within about 2 s, so the broadcast environment would be fetched again for later batches and
#: lost with the one worker holding it. Off on the local clusters weldpath starts.
AMM_KEY = "distributed.scheduler.active-memory-manager.start"


#: Scheduler address schemes weldpath connects with (``tls``/``wss`` need certificates it does
#: not pass; ``ucx`` needs UCX; ``inproc`` is within one process).
SCHEMES = ("tcp", "ws")


def check_scheduler_address(address: str) -> str:
    """``address`` if it is ``[tcp|ws://]HOST:PORT``, else :class:`ParameterError` saying why."""
    import re

    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in SCHEMES:
        raise ParameterError(
            f"--scheduler {address!r}: the {scheme}:// scheme is not supported "
            f"(use {' or '.join(s + '://HOST:PORT' for s in SCHEMES)}; tls needs certificates, "
            "ucx the UCX libraries, which weldpath does not set up)"
        )
    m = re.fullmatch(r"(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})", rest)
    if m is None or not 0 < int(m.group(2)) < 65536:
        raise ParameterError(f"--scheduler {address!r}: give {scheme}://HOST:PORT (port 1-65535)")
    return address


def _quiet_dask_logs() -> None:
    """Dask logs every connection at INFO; keep that for ``-vv`` only."""
    level = logging.DEBUG if log.getEffectiveLevel() <= logging.DEBUG else logging.WARNING
    for name in ("distributed", "dask"):
        logging.getLogger(name).setLevel(level)


@contextlib.contextmanager
def dask_client(
    scheduler: str | None = None,
    n_workers: int | None = None,
    threads_per_worker: int = 1,
    timeout: float = CONNECT_TIMEOUT_S,
) -> Iterator[Any]:
    """A ``distributed.Client`` for the duration of the block.

    ``scheduler`` (``tcp://HOST:8786``): connect to a running cluster (closed again on exit,
    the cluster keeps running). Without it: start a ``LocalCluster`` of ``n_workers``
    processes (default: CPU count) with ``threads_per_worker`` threads each, listening on
    127.0.0.1 only (its HTTP endpoint on a free port, not 8787), returned once every worker
    has registered; it is shut down on exit.
    Dask's own INFO messages are silenced unless weldpath logs at DEBUG (``-vv``).
    """
    if scheduler:
        check_scheduler_address(scheduler)
    distributed = require_distributed()
    _quiet_dask_logs()
    if n_workers is not None and n_workers < 1:
        raise ParameterError(f"Dask workers must be >= 1, got {n_workers}")
    if scheduler:
        try:
            client = distributed.Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise ClusterError(
                f"cannot connect to the Dask scheduler {scheduler}: {exc} "
                "(is `dask scheduler` running there, and the port open?)"
            ) from None
        log.info(
            "connected to Dask scheduler %s (%d workers)",
            scheduler,
            len(client.scheduler_info().get("workers", {})),
        )
        try:
            yield client
        finally:
            client.close()
        return
    workers = n_workers or os.cpu_count() or 1
    import dask

    with _workers_ignore_sigint() as spawned:
        cluster: Any = None
        interrupted = False
        from distributed.deploy.spec import SpecCluster

        known = set(SpecCluster._instances)
        try:
            # (Dask's silence_logs sets the level of every handler of the root logger: the
            # application's, pytest's; they are restored after the start)
            levels = [(h, h.level) for h in logging.getLogger().handlers]
            try:
                with dask.config.set({AMM_KEY: False}):  # the scheduler reads it when it starts
                    cluster = distributed.LocalCluster(
                        n_workers=workers,
                        threads_per_worker=threads_per_worker,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address="127.0.0.1:0",
                        silence_logs=logging.ERROR,
                    )
            except (OSError, TimeoutError, RuntimeError) as exc:
                raise ClusterError(f"cannot start a local Dask cluster: {exc}") from None
            finally:
                for handler, level in levels:
                    handler.setLevel(level)
            log.info(
                "started a local Dask cluster: %d workers x %d threads on 127.0.0.1",
                workers,
                threads_per_worker,
            )
            with distributed.Client(cluster) as client:
                # every worker registered before the first scatter: the environment is
                # broadcast to all of them, so losing one worker never loses it
                try:
                    client.wait_for_workers(workers, timeout=timeout)
                except (TimeoutError, OSError) as exc:
                    raise ClusterError(
                        f"the local Dask cluster's {workers} workers did not all start: {exc}"
                    ) from None
                yield client
        except KeyboardInterrupt:
            # Ctrl-C, also while the cluster starts: the workers are ended at once (they ignore
            # SIGINT, so none prints a traceback), not shut down gracefully (seconds)
            interrupted = True
            cluster = _kill_workers(cluster, spawned, known)
            raise
        finally:
            if cluster is not None:
                try:
                    if not interrupted:
                        cluster.close()  # graceful: the workers finish and leave (seconds)
                except KeyboardInterrupt:
                    # Ctrl-C after the last task, while the cluster shuts down: as above.
                    # (Left to Dask's close at exit, it waited 10 s for the workers.)
                    interrupted = True
                    cluster = _kill_workers(cluster, spawned, known)
                    raise
                finally:
                    if interrupted:
                        with contextlib.suppress(Exception):
                            cluster.close(timeout=0.5)


#: The warning filter that keeps the resource tracker quiet about the killed workers' semaphores.
_QUIET_TRACKER = "ignore:resource_tracker:UserWarning"
#: Put in front of the code a spawned worker process runs first (see _workers_ignore_sigint).
_IGNORE_SIGINT = "import signal; signal.signal(signal.SIGINT, signal.SIG_IGN); "


class _Spawned:
    """The processes a local cluster spawned while :func:`_workers_ignore_sigint` ran: their
    pids are recorded the moment they exist (a worker still reading its start-up data is not
    yet among ``multiprocessing.active_children()``), and after :meth:`stop` no more start."""

    def __init__(self) -> None:
        import threading

        self.lock = threading.Lock()
        self.pids: list[int] = []
        self.stopped = False

    def spawn(self, original: Any, path: Any, args: Any, *rest: Any) -> int:
        if not any(_IGNORE_SIGINT in str(a) for a in args):  # (the resource tracker: kept)
            return int(original(path, args, *rest))
        with self.lock:
            if self.stopped:  # (Ctrl-C came: the nanny's start fails, silently, see _kill_workers)
                raise OSError("weldpath: the local Dask cluster is being shut down")
            # SIGINT blocked in this thread while it forks: the new interpreter inherits the
            # mask, so a Ctrl-C during its start-up (before its first statement ignores SIGINT)
            # stays pending and is then discarded, not printed as a traceback
            import signal

            old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
            try:
                pid = int(original(path, args, *rest))
            finally:
                signal.pthread_sigmask(signal.SIG_SETMASK, old)
            self.pids.append(pid)
            return pid

    def stop(self) -> None:
        """No process starts any more; every one started is killed (SIGKILL: nothing printed).

        A worker killed while it unpickles its start-up data would otherwise outlive this
        process and print a traceback when the semaphores it refers to are gone."""
        import signal

        with self.lock:
            self.stopped = True
            for pid in self.pids:
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)
        import multiprocessing

        for p in multiprocessing.active_children():  # reaped by their own handles
            if p.pid in self.pids:
                with contextlib.suppress(Exception):
                    p.join(0.5)


@contextlib.contextmanager
def _workers_ignore_sigint() -> Iterator[_Spawned]:
    """While the block runs, the processes the local cluster spawns (its workers, also ones it
    restarts) ignore SIGINT from their first statement: a Ctrl-C sent to the whole process
    group reaches them too, and Dask's workers print tracebacks when interrupted. weldpath ends
    them itself (:func:`_kill_workers`). Yields the record of the processes started meanwhile.

    Works with Dask's default ``spawn`` start method (the command line of the new interpreter
    is extended); with another method the workers behave as Dask makes them."""
    import multiprocessing.spawn as spawn
    import multiprocessing.util as mp_util
    import sys

    # Workers ended at Ctrl-C cannot release their semaphores; multiprocessing's resource
    # tracker (started with this interpreter's -W options) then removes them without a warning.
    if _QUIET_TRACKER not in sys.warnoptions:
        sys.warnoptions.append(_QUIET_TRACKER)
    original = spawn.get_command_line
    original_spawn = mp_util.spawnv_passfds
    spawned = _Spawned()

    def command_line(**kwds: Any) -> list[str]:
        cmd = list(original(**kwds))
        if "-c" in cmd[:-1]:
            k = cmd.index("-c") + 1
            cmd[k] = _IGNORE_SIGINT + cmd[k]
        return cmd

    def spawnv_passfds(path: Any, args: Any, passfds: Any) -> int:
        return spawned.spawn(original_spawn, path, args, passfds)

    spawn.get_command_line = command_line
    mp_util.spawnv_passfds = spawnv_passfds
    try:
        yield spawned
    finally:
        spawn.get_command_line = original
        mp_util.spawnv_passfds = original_spawn


#: Set when a local cluster was ended at Ctrl-C (the ``weldpath`` executable then exits at once).
interrupted = False


def _kill_workers(cluster: Any, spawned: _Spawned, known: set[Any]) -> Any:
    """After Ctrl-C: Dask says nothing more, the nannies do not restart the workers, and the
    worker processes end at once. Returns the cluster to close (``cluster``, or the one being
    started when Ctrl-C came, from Dask's list of clusters)."""
    from distributed.core import Status
    from distributed.deploy.spec import SpecCluster

    for name in ("distributed", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    if cluster is None:
        cluster = next((c for c in SpecCluster._instances if c not in known), None)
    for nanny in list(getattr(cluster, "workers", {}).values()):
        with contextlib.suppress(Exception):
            nanny.status = Status.closing_gracefully  # (closes itself once its worker ends)
    spawned.stop()
    # the cluster is closed with a short timeout; Dask's own close at exit would wait for
    # it again (seconds) although its workers are gone and its scheduler ends with us
    import atexit

    from distributed.deploy import spec

    atexit.unregister(spec.close_clusters)
    global interrupted
    interrupted = True
    return cluster
