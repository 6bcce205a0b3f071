"""Grid frame, memory refusal, sealed interiors and NEAR-band guarantees."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from weldpath.environment import ClearanceChecker, GridParams, build_grid
from weldpath.environment.grid import VoxelGrid
from weldpath.environment.labelling import BLOCKED, NEAR, OBSTACLE, SEALED
from weldpath.errors import GridTooLargeError, ParameterError
from weldpath.inputs import Workpiece


def _grid(work: Workpiece, **kw: Any) -> VoxelGrid:
    params = GridParams(**kw)
    return build_grid(work.triangles, work.bounds, params)


def test_default_bounds_leave_free_margin(plate: Workpiece) -> None:
    g = _grid(plate)
    lo, hi = g.origin, g.upper
    grow = 5.0 + 2 * 5.0
    assert np.all(lo <= plate.bounds[0] - grow + 2.5 + 1e-9)
    assert np.all(hi >= plate.bounds[1] + grow - 2.5 - 1e-9)
    # every boundary face of the grid is free
    f = g.flags
    for face in (f[0], f[-1], f[:, 0], f[:, -1], f[:, :, 0], f[:, :, -1]):
        assert not np.any(face & OBSTACLE)


def test_cells_lie_on_global_lattice(plate: Workpiece) -> None:
    g = _grid(plate, bounds=(-31.0, -12.0, -7.0, 33.0, 14.0, 9.0))
    assert np.allclose(g.origin / 5.0, np.round(g.origin / 5.0))
    assert g.origin[0] >= -31.0 - 2.5 and g.upper[0] <= 33.0 + 2.5


def test_thick_solid_interior_is_sealed(thick_block: Workpiece) -> None:
    g = _grid(thick_block)
    centre = g.world_to_index(np.zeros(3))
    assert g.flags[tuple(centre)] & SEALED
    assert not g.flags[tuple(centre)] & OBSTACLE
    assert g.sealed_cells > 0
    # no sealed cell is a 6-neighbour of a traversable one
    trav = g.traversable_mask()
    sealed = (g.flags & SEALED) != 0
    for axis in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        assert not np.any(sealed[tuple(lo)] & trav[tuple(hi)])
        assert not np.any(trav[tuple(lo)] & sealed[tuple(hi)])


def test_memory_estimate_refuses_huge_grid(plate: Workpiece) -> None:
    with pytest.raises(GridTooLargeError) as err:
        _grid(plate, cell=0.05, max_memory_bytes=10_000_000)
    assert "GiB" in str(err.value)
    assert err.value.estimate_bytes > err.value.limit_bytes


@pytest.mark.parametrize(
    "kw",
    [{"cell": 0}, {"cell": -1}, {"clearance": -1}, {"rule": "x"}, {"bounds": (0, 0, 0, -1, 1, 1)}],
)
def test_bad_parameters(kw: dict) -> None:
    with pytest.raises(ParameterError):
        GridParams(**kw)


def test_grid_edges_between_far_cells_keep_clearance(plate: Workpiece) -> None:
    """Cells that are free and not NEAR: every 26-move between two of them keeps the clearance
    exactly (the band radius is chosen so)."""
    g = _grid(plate)
    checker = ClearanceChecker.build(plate.triangles, 20.0)
    rng = np.random.default_rng(1)
    far = np.argwhere((g.flags & (BLOCKED | NEAR)) == 0)
    near_top = far[np.abs(g.index_to_world(far)[:, 2]) < 15]
    moves = np.array(
        [
            (i, j, k)
            for i in (-1, 0, 1)
            for j in (-1, 0, 1)
            for k in (-1, 0, 1)
            if (i, j, k) != (0, 0, 0)
        ]
    )
    checked = 0
    for idx in near_top[rng.choice(len(near_top), 300)]:
        for m in moves:
            nb = idx + m
            if not g.contains_index(nb) or g.flags[tuple(nb)] & (BLOCKED | NEAR):
                continue
            a, b = g.index_to_world(idx), g.index_to_world(nb)
            assert checker.segment_distance(a, b) >= g.clearance - 1e-9
            checked += 1
    assert checked > 1000


def _sealed_by_labelling(flags: np.ndarray) -> np.ndarray:
    """The reference: scipy's 6-connected labelling of the free cells, the components that
    touch the grid's boundary outside."""
    from scipy import ndimage

    free = (flags & OBSTACLE) == 0
    labels, n = ndimage.label(free)
    outside = np.zeros(n + 1, dtype=bool)
    for face in (labels[0], labels[-1], labels[:, 0], labels[:, -1], labels[:, :, 0]):
        outside[np.unique(face)] = True
    outside[np.unique(labels[:, :, -1])] = True
    outside[0] = False
    return free & ~outside[labels]


@settings(max_examples=60)
@given(
    shape=st.tuples(st.integers(1, 9), st.integers(1, 9), st.integers(1, 9)),
    density=st.floats(0.0, 0.9),
    seed=st.integers(0, 2**31),
)
def test_sealing_matches_a_component_labelling(
    shape: tuple[int, int, int], density: float, seed: int
) -> None:
    """mark_sealed (runs along z in a union-find) seals exactly the free cells that scipy's
    6-connected labelling finds in components away from the boundary, on random grids, and
    leaves the other bits as they were."""
    from weldpath.environment.labelling import mark_sealed

    rng = np.random.default_rng(seed)
    flags = np.where(rng.random(shape) < density, OBSTACLE, 0).astype(np.uint8)
    flags[(flags == 0) & (rng.random(shape) < 0.3)] |= NEAR
    want = _sealed_by_labelling(flags)
    got = flags.copy()
    assert mark_sealed(got) == int(want.sum())
    np.testing.assert_array_equal((got & SEALED) != 0, want)
    np.testing.assert_array_equal(got & ~SEALED, flags)


def test_sealing_a_closed_box_with_a_maze_inside() -> None:
    """A box's walls enclose a winding free corridor (a spiral of obstacle walls): all of it
    is sealed; a hole in the wall opens all of it."""
    from weldpath.environment.labelling import mark_sealed

    n = 21
    flags = np.zeros((n, n, n), dtype=np.uint8)
    flags[2:-2, 2:-2, 2:-2] = OBSTACLE
    inner = np.zeros((n - 6, n - 6, n - 6), dtype=np.uint8)
    for k in range(0, inner.shape[2], 2):  # layers of free cells joined at alternating ends
        inner[:, :, k] = 0
        if k + 1 < inner.shape[2]:
            inner[:, :, k + 1] = OBSTACLE
            inner[0 if k % 4 == 0 else -1, 0, k + 1] = 0
    flags[3:-3, 3:-3, 3:-3] = inner
    want = _sealed_by_labelling(flags)
    assert want.sum() > 0
    got = flags.copy()
    assert mark_sealed(got) == int(want.sum())
    np.testing.assert_array_equal((got & SEALED) != 0, want)
    opened = flags.copy()
    opened[3, 3, 2] = 0  # (below the corridor's first layer)
    opened[3, 3, 1] = 0
    assert mark_sealed(opened) == int(_sealed_by_labelling(opened).sum()) == 0
