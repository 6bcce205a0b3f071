"""Small, named scenes shared by the tests."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, settings

from weldpath.inputs import Joint, Workpiece

# The suite writes bytecode whatever the environment says. With PYTHONDONTWRITEBYTECODE set
# (as on some CI machines) every CLI subprocess compiles weldpath from source and every pytest
# worker rewrites every test module again: tests/cli took 68-72 s instead of 50-57 s, back to
# back on 2 cores. Popped here, before the workers and the subprocesses start.
sys.dont_write_bytecode = False
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
# One BLAS thread per process. The suite runs one pytest-xdist worker per core, so OpenBLAS's
# own pool (a thread per core in every worker and every CLI subprocess) only oversubscribes the
# cores, and its threads spin while they wait: the gun-access brute force (matrix products of
# the gun's sampled surface) took 5.6-8.9 s with the pool and 1.8-4.6 s without, alone in one
# process, and 21 s beside a second worker. Set here, before NumPy is first imported (in the
# controller, which passes it on to the workers, and in each worker); a value already set wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def plate_workpiece(size: float = 100.0, thickness: float = 4.0) -> Workpiece:
    """A closed box plate centred at the origin, top face at z = thickness / 2."""
    box = trimesh.creation.box(extents=(size, size, thickness))
    return Workpiece.from_triangles(box.triangles, name="plate")


@pytest.fixture
def plate() -> Workpiece:
    """A 100 x 100 x 4 mm plate; top face at z = 2."""
    return plate_workpiece()


@pytest.fixture
def plate_joints() -> list[Joint]:
    """Two joints on the plate's top face, 60 mm apart, normals up."""
    up = np.array([0.0, 0.0, 1.0])
    return [Joint("a", np.array([-30.0, 0.0, 2.0]), up), Joint("b", np.array([30.0, 0.0, 2.0]), up)]


@pytest.fixture
def thick_block() -> Workpiece:
    """A 60 mm closed cube: its interior is free by the clearance rule but sealed from outside."""
    box = trimesh.creation.box(extents=(60.0, 60.0, 60.0))
    return Workpiece.from_triangles(box.triangles, name="block")


# Hypothesis: no per-example deadline anywhere (a deadline is a timed assertion, and on 2
# shared cores an example's time says nothing); in CI (.ci/run sets WELDPATH_HYPOTHESIS=ci)
# the examples are derandomised, so a run cannot fail on examples no earlier run drew.
# Locally they are drawn afresh each run, to keep exploring.
settings.register_profile("default-weldpath", deadline=None)
settings.register_profile(
    "ci", deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("ci" if os.environ.get("WELDPATH_HYPOTHESIS") == "ci" else "default-weldpath")


#: The few tests that take ten seconds or more (real processes: Ctrl-C at random moments, a
#: browser, a Dask cluster). They run first, so the parallel workers do not end waiting on one.
LONG = (
    "test_sigint.py::",
    "test_report_in_a_headless_browser",
    "test_the_robot_report_in_a_headless_browser",
    "test_dask_cli.py::",
    "test_dask_sigint.py::",
    "test_the_checks_path_loop_never_misses_a_dense_collision",
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """First the tests on the shared Dask cluster (tests/distributed/conftest.py: it runs
    from the first of them to the last), then the modules that hold a long test, whole (their
    module fixtures, a planned report say, are then built on one worker, not on both), then
    the rest."""
    long = {item.path for item in items if any(key in item.nodeid for key in LONG)}

    def rank(item: pytest.Item) -> int:
        if "dask_client" in getattr(item, "fixturenames", ()):
            return 0
        return 1 if item.path in long else 2

    items.sort(key=rank)
