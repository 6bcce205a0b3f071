"""The coarse level: regions partition the traversable cells, its graph connects exactly the
6-connected ones, and its bounded searches agree with full Dijkstra."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy import ndimage

from weldpath.environment import EnvironmentParams, GridParams, build_environment
from weldpath.environment.coarse import CoarseGraph
from weldpath.environment.labelling import BLOCKED
from weldpath.inputs import Joint, Workpiece


def random_flags(shape: tuple[int, int, int], density: float, seed: int) -> np.ndarray:
    """A grid of random obstacle cells (bit 1) for the graph properties."""
    rng = np.random.default_rng(seed)
    return (rng.random(shape) < density).astype(np.uint8)


@pytest.mark.parametrize("block", [2, 3, 4, 8])
@pytest.mark.parametrize("seed", [0, 1])
def test_regions_partition_the_traversable_cells_within_blocks(block: int, seed: int) -> None:
    flags = random_flags((13, 11, 9), 0.35, seed)
    g = CoarseGraph.build(flags, np.zeros(3), 5.0, block)
    trav = (flags & BLOCKED) == 0
    assert np.array_equal(g.labels > 0, trav)
    idx = np.argwhere(trav)
    reg = g.region_of(idx)
    assert (reg >= 0).all() and reg.max() == g.n_regions - 1
    # a region never spans two blocks, and its cells are 6-connected inside the block
    blocks = idx // block
    for r in np.unique(reg):
        cells = idx[reg == r]
        assert len({tuple(b) for b in blocks[reg == r]}) == 1
        mask = np.zeros(flags.shape, dtype=bool)
        mask[tuple(cells.T)] = True
        assert ndimage.label(mask)[1] == 1
    assert g.sizes.sum() == trav.sum()


@pytest.mark.parametrize("block", [2, 4, 8])
@pytest.mark.parametrize("seed", [3, 4, 5])
def test_graph_connects_exactly_the_six_connected_cells(block: int, seed: int) -> None:
    flags = random_flags((14, 12, 10), 0.45, seed)
    g = CoarseGraph.build(flags, np.zeros(3), 5.0, block)
    labels, _ = ndimage.label((flags & BLOCKED) == 0)
    idx = np.argwhere(labels > 0)
    rng = np.random.default_rng(seed)
    for _ in range(300):
        a, b = idx[rng.integers(len(idx), size=2)]
        assert g.joins(a, b) == (labels[tuple(a)] == labels[tuple(b)])


def test_bounded_searches_agree_with_full_dijkstra() -> None:
    flags = random_flags((24, 20, 16), 0.3, 7)
    g = CoarseGraph.build(flags, np.zeros(3), 5.0, 4)
    rng = np.random.default_rng(7)
    idx = np.argwhere((flags & BLOCKED) == 0)
    regions = g.region_of(idx[rng.choice(len(idx), 40, replace=False)])
    distinct, rows, frontier = g.nearest(regions, k=6, slack=10.0)
    for s, r in enumerate(distinct):
        full, _ = g.distances(np.array([r]))
        settled = np.isfinite(rows[s])
        assert settled.sum() >= min(6, np.isfinite(full[regions]).sum())
        assert np.allclose(rows[s][settled], full[regions][settled])
        # every point it did not settle is at least as far as the search went
        assert (full[regions][~settled] >= frontier[s] - 1e-9).all()


def test_a_wall_across_the_grid_splits_it_and_the_leg_is_no_path_without_search() -> None:
    """A plate spanning the whole (cropped) grid leaves two traversable halves: the default
    planner says NO_PATH from the coarse level, without expanding a cell."""
    from weldpath.local import PLANNERS

    wall = trimesh.creation.box(extents=(4, 200, 200))
    work = Workpiece.from_triangles(wall.triangles, name="wall")
    joints = [
        Joint("a", np.array([-2.0, 0.0, 0.0]), np.array([-1.0, 0, 0])),
        Joint("b", np.array([2.0, 0.0, 0.0]), np.array([1.0, 0, 0])),
    ]
    env = build_environment(
        work,
        joints,
        EnvironmentParams(grid=GridParams(bounds=(-60, -60, -60, 60, 60, 60)), coarse_block=4),
    )
    a, b = env.virtual_positions()
    spec = PLANNERS["lazy-theta"]
    res = spec.function(env, a, b, spec.default_params(), np.random.default_rng(0))
    assert res.status.value == "no_path"
    assert res.iterations == 0


def test_next_hops_follow_shortest_paths_to_the_source() -> None:
    """Each settled region's hop is a neighbour on a shortest path: edge plus its distance is
    the region's own, and following hops reaches the source with the distance falling."""
    flags = random_flags((20, 18, 16), 0.3, 11)
    g = CoarseGraph.build(flags, np.zeros(3), 5.0, 4)
    free = g.region_of(np.argwhere((flags & BLOCKED) == 0))
    src, far = int(free[0]), int(free[len(free) // 2])
    full, _ = g.distances(np.array([src]))
    bounded, _ = g.distances(np.array([src]), targets=np.array([far]), slack=5.0)
    assert 0 < np.isfinite(bounded).sum() < np.isfinite(full).sum()  # (a bounded search)
    for dist in (full, bounded):
        hop = g.next_hops(dist)
        assert hop[src] == -1
        assert (hop[~np.isfinite(dist)] == -1).all()
        for r in np.flatnonzero(np.isfinite(dist)):
            if r == src:
                continue
            p = int(hop[r])
            row = slice(g.indptr[r], g.indptr[r + 1])
            nbrs, w = g.indices[row], g.weights[row]
            assert p in nbrs
            assert w[nbrs == p][0] + dist[p] == pytest.approx(dist[r], abs=1e-9)
            steps, v = 0, int(r)
            while v != src:
                assert dist[hop[v]] < dist[v]
                v, steps = int(hop[v]), steps + 1
                assert steps <= g.n_regions
