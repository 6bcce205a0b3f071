"""A loopback Dask cluster shared by the distributed tests (2 worker processes, 1 thread each).

It is started by the first test that asks for it and closed as soon as the next test on this
pytest worker does not need it: an idle cluster costs about 0.1 s of CPU a second (the
scheduler's loop here, the workers' heartbeats), some 16 s over the rest of a 2-core suite.
The tests that use it run first (tests/conftest.py), so it starts once per run.
"""

from __future__ import annotations

import contextlib
from typing import Any

# distributed is in the test extra (README: pip install ".[test]"): without it these tests fail
# loudly instead of skipping silently.
import distributed  # noqa: F401
import pytest

FIXTURE = "dask_client"

#: the running cluster's client and the stack that closes it (empty when none runs)
_RUNNING: dict[str, Any] = {}


@pytest.fixture
def dask_client() -> Any:
    """A ``distributed.Client`` on a 2-worker ``LocalCluster`` bound to 127.0.0.1."""
    if "client" not in _RUNNING:
        from weldpath.distributed.cluster import dask_client as make_client

        stack = contextlib.ExitStack()
        _RUNNING["client"] = stack.enter_context(make_client(n_workers=2, threads_per_worker=1))
        _RUNNING["stack"] = stack
    return _RUNNING["client"]


def _close() -> None:
    stack = _RUNNING.pop("stack", None)
    _RUNNING.pop("client", None)
    if stack is not None:
        stack.close()


#: [legs] keys that say how legs are run, not what they are (recorded in the plan's config)
EXECUTION_KEYS = ("workers", "batch_size", "serial_below")


def strip_timings(obj: Any) -> Any:
    """A plan dict without its wall-clock fields (``times``, ``*time_s``), which differ run to
    run, and without the execution knobs of ``parameters.config.legs``; everything else must be
    identical."""
    if isinstance(obj, dict):
        out = {
            k: strip_timings(v) for k, v in obj.items() if k != "times" and not k.endswith("time_s")
        }
        legs = out.get("config", {}).get("legs") if isinstance(out.get("config"), dict) else None
        if isinstance(legs, dict):
            for key in EXECUTION_KEYS:
                legs.pop(key, None)
        return out
    if isinstance(obj, list):
        return [strip_timings(v) for v in obj]
    return obj


def pytest_runtest_teardown(item: pytest.Item, nextitem: pytest.Item | None) -> None:
    """Close the cluster when the next test here does not use it (or none follows)."""
    if nextitem is None or FIXTURE not in getattr(nextitem, "fixturenames", ()):
        _close()


def pytest_sessionfinish() -> None:
    _close()
