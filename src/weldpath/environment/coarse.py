"""A coarse level of the grid: the free space cut into blocks, each block into its regions.

On a car body a leg between joints 131 mm apart on the two sides of the roof is 5 m long: the
torch must go out through a window. A fine search guided by the straight-line distance floods
the whole cabin first (tens of millions of cells). This module gives the planners a map of the
free space two to three orders of magnitude smaller than the grid:

* The grid is cut into cubic **blocks** of ``block`` cells (default 8, 40 mm at 5 mm cells).
* Inside each block the traversable cells (free and reachable from outside) fall into
  6-connected **regions**. A sheet that crosses a block splits it into one region per side, so
  the coarse level never connects the two sides of a sheet that the fine grid keeps apart.
* Regions of neighbouring blocks (the 26 block neighbours) are joined when a fine move connects
  them (a face pair of traversable cells, or a diagonal pair whose bounding box is traversable,
  the no-corner-cutting rule of :mod:`weldpath.environment.motion`). The edge weight is the
  distance between the regions' centroids.

Two regions are connected in this graph exactly when their cells are 6-connected through
traversable cells, which every legal fine path needs: a leg whose ends lie in unconnected
regions has no path, and is known to have none without a search. Distances in the graph
(:meth:`CoarseGraph.distances`) are estimates of the collision-free distance, good to about a
block: they guide the fine search (:mod:`weldpath.local.grid_kernel`) and pick neighbours and
leg estimates in lazy leg planning (:mod:`weldpath.legs`). They are not lower bounds, and
nothing uses them as one.

Memory: one uint8 label per cell plus a few words per region (regions are typically 1-2 per
block, so about 1/300 of the cells).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from weldpath.environment.labelling import BLOCKED as _BLOCKED
from weldpath.environment.motion import cell_traversable

log = logging.getLogger(__name__)

#: Largest number of regions one block may hold (uint8 labels, 0 = not traversable). Further
#: regions of a block (only possible in pathological checkerboards) are merged into the last:
#: the coarse level then joins them, which only makes its estimates optimistic there.
MAX_REGIONS = 255

#: The 13 block-neighbour directions with a positive first non-zero component (each unordered
#: block pair is scanned once).
_DIRS = np.array(
    [
        d
        for d in ((i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1))
        if d > (0, 0, 0)
    ],
    dtype=np.int64,
)


@njit(cache=True)
def _label_blocks(flags: np.ndarray, block: int, labels: np.ndarray) -> np.ndarray:
    """Write the local region label (1..) of every traversable cell into ``labels`` and
    return the number of regions of each block (flat block index)."""
    nx, ny, nz = flags.shape
    bx, by, bz = -(-nx // block), -(-ny // block), -(-nz // block)
    counts = np.zeros(bx * by * bz, dtype=np.int32)
    stack = np.empty((block * block * block, 3), dtype=np.int64)
    for bi in range(bx):
        for bj in range(by):
            for bk in range(bz):
                i0, j0, k0 = bi * block, bj * block, bk * block
                i1, j1, k1 = min(i0 + block, nx), min(j0 + block, ny), min(k0 + block, nz)
                # most blocks are all free space: one region, without a flood
                whole = True
                for i in range(i0, i1):
                    for j in range(j0, j1):
                        for k in range(k0, k1):
                            if (flags[i, j, k] & _BLOCKED) != 0:
                                whole = False
                                break
                        if not whole:
                            break
                    if not whole:
                        break
                if whole:
                    labels[i0:i1, j0:j1, k0:k1] = 1
                    counts[(bi * by + bj) * bz + bk] = 1
                    continue
                n = 0
                for i in range(i0, i1):
                    for j in range(j0, j1):
                        for k in range(k0, k1):
                            if labels[i, j, k] != 0 or not cell_traversable(flags, i, j, k):
                                continue
                            if n < MAX_REGIONS:
                                n += 1
                            lab = np.uint8(n)
                            labels[i, j, k] = lab
                            stack[0, 0], stack[0, 1], stack[0, 2] = i, j, k
                            top = 1
                            while top > 0:
                                top -= 1
                                ci, cj, ck = stack[top, 0], stack[top, 1], stack[top, 2]
                                for ax in range(3):
                                    for s in (-1, 1):
                                        vi, vj, vk = ci, cj, ck
                                        if ax == 0:
                                            vi += s
                                        elif ax == 1:
                                            vj += s
                                        else:
                                            vk += s
                                        if (
                                            vi < i0
                                            or vj < j0
                                            or vk < k0
                                            or vi >= i1
                                            or vj >= j1
                                            or vk >= k1
                                        ):
                                            continue
                                        if labels[vi, vj, vk] != 0 or not cell_traversable(
                                            flags, vi, vj, vk
                                        ):
                                            continue
                                        labels[vi, vj, vk] = lab
                                        stack[top, 0], stack[top, 1], stack[top, 2] = vi, vj, vk
                                        top += 1
                counts[(bi * by + bj) * bz + bk] = n
    return counts


@njit(cache=True)
def _centroids(
    labels: np.ndarray,
    block: int,
    offsets: np.ndarray,
    n_regions: int,
    origin: np.ndarray,
    cell: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(R, 3) centroid of each region and (R,) its number of cells."""
    nx, ny, nz = labels.shape
    bx, by, bz = -(-nx // block), -(-ny // block), -(-nz // block)
    acc = np.zeros((n_regions, 3))
    size = np.zeros(n_regions, dtype=np.int64)
    for bi in range(bx):  # block by block: no index divisions per cell
        for bj in range(by):
            for bk in range(bz):
                base = offsets[(bi * by + bj) * bz + bk] - 1
                i0, j0, k0 = bi * block, bj * block, bk * block
                for i in range(i0, min(i0 + block, nx)):
                    for j in range(j0, min(j0 + block, ny)):
                        for k in range(k0, min(k0 + block, nz)):
                            lab = labels[i, j, k]
                            if lab == 0:
                                continue
                            r = base + lab
                            acc[r, 0] += origin[0] + i * cell
                            acc[r, 1] += origin[1] + j * cell
                            acc[r, 2] += origin[2] + k * cell
                            size[r] += 1
    for r in range(n_regions):
        if size[r] > 0:
            for c in range(3):  # (element-wise: a row operation compiles numba's shape checks)
                acc[r, c] /= size[r]
    return acc, size


@njit(cache=True, inline="always")
def region_at(labels: np.ndarray, offsets: np.ndarray, block: int, i: int, j: int, k: int) -> int:
    """Region of cell ``(i, j, k)``, -1 if it is not traversable."""
    lab = labels[i, j, k]
    if lab == 0:
        return -1
    _, ny, nz = labels.shape
    by, bz = -(-ny // block), -(-nz // block)
    return offsets[((i // block) * by + j // block) * bz + k // block] + lab - 1


@njit(cache=True)
def _edges(
    labels: np.ndarray, flags: np.ndarray, block: int, offsets: np.ndarray, dirs: np.ndarray
) -> np.ndarray:
    """(m, 2) region pairs joined by a fine move across a block face, edge or corner, each
    unordered pair once."""
    nx, ny, nz = labels.shape
    bx, by, bz = -(-nx // block), -(-ny // block), -(-nz // block)
    cap = 1 << 16
    out = np.empty((cap, 2), dtype=np.int64)
    m = 0
    local = np.empty((64, 2), dtype=np.int64)
    for bi in range(bx):
        for bj in range(by):
            for bk in range(bz):
                for e in range(dirs.shape[0]):
                    di, dj, dk = dirs[e, 0], dirs[e, 1], dirs[e, 2]
                    ci, cj, ck = bi + di, bj + dj, bk + dk
                    if ci < 0 or cj < 0 or ck < 0 or ci >= bx or cj >= by or ck >= bz:
                        continue
                    nloc = 0
                    # cells of block b on its side of the shared face/edge/corner: along each
                    # axis the last layer (d = +1), the first (d = -1) or all (d = 0)
                    lo = np.empty(3, dtype=np.int64)
                    hi = np.empty(3, dtype=np.int64)
                    base = (bi * block, bj * block, bk * block)
                    dims = (nx, ny, nz)
                    dd = (di, dj, dk)
                    for ax in range(3):
                        end = min(base[ax] + block, dims[ax]) - 1
                        if dd[ax] == 1:
                            lo[ax] = end
                            hi[ax] = end
                        elif dd[ax] == -1:
                            lo[ax] = base[ax]
                            hi[ax] = base[ax]
                        else:
                            lo[ax] = base[ax]
                            hi[ax] = end
                    for i in range(lo[0], hi[0] + 1):
                        for j in range(lo[1], hi[1] + 1):
                            for k in range(lo[2], hi[2] + 1):
                                if labels[i, j, k] == 0:
                                    continue
                                vi, vj, vk = i + di, j + dj, k + dk
                                if labels[vi, vj, vk] == 0:
                                    continue
                                ok = True  # no corner cutting: the move's box is traversable
                                for a in range(min(i, vi), max(i, vi) + 1):
                                    for b in range(min(j, vj), max(j, vj) + 1):
                                        for c in range(min(k, vk), max(k, vk) + 1):
                                            if not cell_traversable(flags, a, b, c):
                                                ok = False
                                if not ok:
                                    continue
                                r1 = region_at(labels, offsets, block, i, j, k)
                                r2 = region_at(labels, offsets, block, vi, vj, vk)
                                dup = False
                                for q in range(nloc):
                                    if local[q, 0] == r1 and local[q, 1] == r2:
                                        dup = True
                                        break
                                if dup:
                                    continue
                                if nloc < local.shape[0]:
                                    local[nloc, 0], local[nloc, 1] = r1, r2
                                    nloc += 1
                                if m == out.shape[0]:
                                    grown = np.empty((2 * out.shape[0], 2), dtype=np.int64)
                                    for q in range(m):  # (element-wise: no shape checks)
                                        grown[q, 0], grown[q, 1] = out[q, 0], out[q, 1]
                                    out = grown
                                out[m, 0], out[m, 1] = r1, r2
                                m += 1
    return out[:m]


@njit(cache=True, inline="always")
def _push(
    heap_d: np.ndarray, heap_v: np.ndarray, size: int, d: float, v: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """Push ``(d, v)`` on the binary min-heap ``heap_d``/``heap_v`` of ``size`` entries,
    growing its arrays when full; returns the (possibly new) arrays and the new size."""
    if size == heap_d.shape[0]:
        heap_d = np.concatenate((heap_d, np.empty(size)))
        heap_v = np.concatenate((heap_v, np.empty(size, dtype=np.int64)))
    pos = size
    while pos > 0 and heap_d[(pos - 1) >> 1] > d:
        heap_d[pos], heap_v[pos] = heap_d[(pos - 1) >> 1], heap_v[(pos - 1) >> 1]
        pos = (pos - 1) >> 1
    heap_d[pos], heap_v[pos] = d, v
    return heap_d, heap_v, size + 1


@njit(cache=True, inline="always")
def _pop(heap_d: np.ndarray, heap_v: np.ndarray, size: int) -> tuple[float, int, int]:
    """Pop the smallest entry; returns (distance, node, new size)."""
    du, u = heap_d[0], heap_v[0]
    size -= 1
    if size > 0:  # sift the last entry down from the root
        xd, xv = heap_d[size], heap_v[size]
        pos = 0
        while True:
            c = 2 * pos + 1
            if c >= size:
                break
            if c + 1 < size and heap_d[c + 1] < heap_d[c]:
                c += 1
            if heap_d[c] >= xd:
                break
            heap_d[pos], heap_v[pos] = heap_d[c], heap_v[c]
            pos = c
        heap_d[pos], heap_v[pos] = xd, xv
    return du, u, size


@njit(cache=True)
def _dijkstra(
    indptr: np.ndarray,
    indices: np.ndarray,
    weights: np.ndarray,
    sources: np.ndarray,
    source_dist: np.ndarray,
    targets: np.ndarray,
    slack: float,
    out: np.ndarray,
) -> float:
    """Dijkstra from ``sources`` (with initial distances) over the CSR graph into ``out``
    (inf where not settled). Stops once every region in ``targets`` is settled and the
    frontier has passed ``slack`` beyond the farthest of them (all of the graph when
    ``targets`` is empty). Returns the last settled distance (a lower bound of every region
    left unsettled)."""
    n = indptr.shape[0] - 1
    out[:] = np.inf
    done = np.zeros(n, dtype=np.bool_)
    want = np.zeros(n, dtype=np.bool_)
    left = 0
    for t in targets:
        if not want[t]:
            want[t] = True
            left += 1
    heap_d = np.empty(max(16, 4 * sources.shape[0]), dtype=np.float64)
    heap_v = np.empty(heap_d.shape[0], dtype=np.int64)
    size = 0
    for s in range(sources.shape[0]):
        v = sources[s]
        if source_dist[s] < out[v]:
            out[v] = source_dist[s]
            heap_d, heap_v, size = _push(heap_d, heap_v, size, source_dist[s], v)
    limit = np.inf
    last = 0.0
    while size > 0:
        du, u, size = _pop(heap_d, heap_v, size)
        if done[u] or du > out[u]:
            continue
        if du > limit:
            break
        done[u] = True
        last = du
        if want[u]:
            left -= 1
            if left == 0:
                limit = du + slack
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            nd = du + weights[e]
            if nd < out[v]:
                out[v] = nd
                heap_d, heap_v, size = _push(heap_d, heap_v, size, nd, v)
    for v in range(n):
        if not done[v]:
            out[v] = np.inf
    return last


@njit(cache=True)
def _nearest_rows(
    indptr: np.ndarray,
    indices: np.ndarray,
    weights: np.ndarray,
    sources: np.ndarray,
    member_ptr: np.ndarray,
    members: np.ndarray,
    k: int,
    slack: float,
    out: np.ndarray,
    frontier: np.ndarray,
) -> None:
    """One bounded Dijkstra per region of ``sources`` (S,): row ``s`` of ``out`` (S, n) gets the
    graph distance to the region of every one of the ``n`` points that the search settled
    (``inf`` elsewhere). A search stops ``slack`` mm after it has settled the regions of ``k``
    points; ``frontier[s]`` is then the distance reached (every unsettled region is at least
    that far), or ``inf`` when the search ran out of graph (unsettled regions are unreachable).
    ``member_ptr``/``members``: the points of each region, CSR."""
    n_reg = indptr.shape[0] - 1
    for s in range(sources.shape[0]):
        dist = np.full(n_reg, np.inf)
        done = np.zeros(n_reg, dtype=np.bool_)
        heap_d = np.empty(64)
        heap_v = np.empty(64, dtype=np.int64)
        src = sources[s]
        dist[src] = 0.0
        heap_d, heap_v, size = _push(heap_d, heap_v, 0, 0.0, src)
        count = 0
        limit = np.inf
        reached = np.inf
        while size > 0:
            du, u, size = _pop(heap_d, heap_v, size)
            if done[u] or du > dist[u]:
                continue
            if du > limit:
                reached = du
                break
            done[u] = True
            for m in range(member_ptr[u], member_ptr[u + 1]):
                out[s, members[m]] = du
                count += 1
            if count >= k and limit == np.inf:
                limit = du + slack
            for e in range(indptr[u], indptr[u + 1]):
                v = indices[e]
                nd = du + weights[e]
                if nd < dist[v]:
                    dist[v] = nd
                    heap_d, heap_v, size = _push(heap_d, heap_v, size, nd, v)
        frontier[s] = reached


@dataclass(frozen=True)
class CoarseGraph:
    """Regions of the grid's blocks and the graph joining them (see the module docstring).

    Attributes
    ----------
    block
        Block side in cells.
    labels
        (nx, ny, nz) uint8: region label of each cell inside its block (0: not traversable).
    offsets
        (blocks,) int64: index of the first region of each block (flat block index).
    centroids
        (R, 3) float mm: centroid of each region's cell centres.
    component
        (R,) int64: connected component of each region in the graph.
    indptr, indices, weights
        The graph in CSR form, both directions of every edge; weights in mm.
    """

    block: int
    labels: np.ndarray
    offsets: np.ndarray
    centroids: np.ndarray
    sizes: np.ndarray
    component: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    weights: np.ndarray
    origin: np.ndarray
    cell: float
    time_s: float = 0.0

    @classmethod
    def build(
        cls, flags: np.ndarray, origin: np.ndarray, cell: float, block: int = 8
    ) -> CoarseGraph:
        """The coarse level of the labelled grid ``flags`` (nx, ny, nz) uint8."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        t0 = time.perf_counter()
        block = int(block)
        labels = np.zeros(flags.shape, dtype=np.uint8)
        counts = _label_blocks(np.ascontiguousarray(flags), block, labels)
        offsets = np.zeros(len(counts), dtype=np.int64)
        np.cumsum(counts[:-1], out=offsets[1:])
        n = int(counts.sum())
        org = np.asarray(origin, dtype=np.float64)
        centroids, sizes = _centroids(labels, block, offsets, n, org, float(cell))
        pairs = np.unique(_edges(labels, flags, block, offsets, _DIRS), axis=0)
        w = np.linalg.norm(centroids[pairs[:, 0]] - centroids[pairs[:, 1]], axis=1)
        rows = np.concatenate([pairs[:, 0], pairs[:, 1]])
        cols = np.concatenate([pairs[:, 1], pairs[:, 0]])
        adj = coo_matrix((np.concatenate([w, w]), (rows, cols)), shape=(n, n)).tocsr()
        adj.sort_indices()
        _, comp = connected_components(adj, directed=False)
        elapsed = time.perf_counter() - t0
        log.info(
            "coarse level: %d regions in %d blocks of %d^3 cells, %d edges, %.2f s",
            n,
            len(counts),
            block,
            len(pairs),
            elapsed,
        )
        return cls(
            block,
            labels,
            offsets,
            centroids,
            sizes,
            comp.astype(np.int64),
            adj.indptr.astype(np.int64),
            adj.indices.astype(np.int64),
            adj.data.astype(np.float64),
            org,
            float(cell),
            elapsed,
        )

    @property
    def n_regions(self) -> int:
        return len(self.centroids)

    @property
    def nbytes(self) -> int:
        return int(
            sum(
                a.nbytes
                for a in (
                    self.labels,
                    self.offsets,
                    self.centroids,
                    self.sizes,
                    self.component,
                    self.indptr,
                    self.indices,
                    self.weights,
                )
            )
        )

    def region_of(self, idx: np.ndarray) -> np.ndarray:
        """Region (...,) of cell indices ``idx`` (..., 3); -1 outside the grid or where the
        cell is not traversable."""
        idx = np.asarray(idx, dtype=np.int64)
        shape = np.array(self.labels.shape)
        inside = np.all((idx >= 0) & (idx < shape), axis=-1)
        safe = np.where(inside[..., None], idx, 0)
        lab = self.labels[safe[..., 0], safe[..., 1], safe[..., 2]].astype(np.int64)
        b = self.block
        by, bz = -(-shape[1] // b), -(-shape[2] // b)
        flat = ((safe[..., 0] // b) * by + safe[..., 1] // b) * bz + safe[..., 2] // b
        reg = self.offsets[flat] + lab - 1
        return np.where(inside & (lab > 0), reg, -1)

    def distances(
        self,
        sources: np.ndarray,
        source_dist: np.ndarray | None = None,
        targets: np.ndarray | None = None,
        slack: float = math.inf,
    ) -> tuple[np.ndarray, float]:
        """Graph distances (R,) mm from the regions ``sources`` (inf where not settled) and
        the distance reached when the search stopped: all regions, or once every region of
        ``targets`` is settled and the frontier is ``slack`` mm past the farthest."""
        src = np.asarray(sources, dtype=np.int64).reshape(-1)
        sd = (
            np.zeros(len(src))
            if source_dist is None
            else np.asarray(source_dist, dtype=np.float64).reshape(-1)
        )
        tg = (
            np.empty(0, dtype=np.int64)
            if targets is None
            else np.asarray(targets, dtype=np.int64).reshape(-1)
        )
        out = np.empty(self.n_regions)
        last = _dijkstra(self.indptr, self.indices, self.weights, src, sd, tg, float(slack), out)
        return out, float(last)

    def next_hops(self, dist: np.ndarray) -> np.ndarray:
        """Each region's neighbour on a shortest coarse path to the sources of ``dist`` (as
        :meth:`distances` returns it): the first one whose edge weight plus distance is the
        region's own distance; -1 where the region is unsettled or a source. The work follows
        the settled regions (a bounded search settles a few thousand), not the graph."""
        hop = np.full(self.n_regions, -1, dtype=np.int64)
        deg = np.diff(self.indptr)
        rows = np.flatnonzero(np.isfinite(dist) & (deg > 0))
        if len(rows) == 0:
            return hop
        counts = deg[rows]
        first_of_row = np.zeros(len(rows), dtype=np.int64)
        np.cumsum(counts[:-1], out=first_of_row[1:])
        # the settled rows' edges, row after row
        edge = np.repeat(self.indptr[rows] - first_of_row, counts) + np.arange(counts.sum())
        via = self.weights[edge] + dist[self.indices[edge]]
        best = np.minimum.reduceat(via, first_of_row)
        row = np.repeat(np.arange(len(rows)), counts)
        hits = np.flatnonzero(via <= best[row])
        lead = np.ones(len(hits), dtype=bool)  # (the first hit of each row)
        lead[1:] = row[hits[1:]] != row[hits[:-1]]
        hits = hits[lead]
        ok = best[row[hits]] <= dist[rows[row[hits]]] * (1.0 + 1e-12)
        hop[rows[row[hits[ok]]]] = self.indices[edge[hits[ok]]]
        return hop

    def nearest(
        self, regions: np.ndarray, k: int, slack: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Bounded one-to-many distances between points given by their ``regions`` (n,) (-1:
        not traversable): one Dijkstra per distinct region, each stopped ``slack`` mm after it
        has settled the regions of ``k`` points (see :func:`_nearest_rows`).

        Returns the distinct regions (S,), their rows of distances to the n points (S, n),
        ``inf`` where not settled, and each search's frontier (S,)."""
        reg = np.asarray(regions, dtype=np.int64).reshape(-1)
        distinct = np.unique(reg[reg >= 0])
        order = np.argsort(reg, kind="stable")
        order = order[reg[order] >= 0]
        counts = np.bincount(reg[order], minlength=self.n_regions)
        ptr = np.zeros(self.n_regions + 1, dtype=np.int64)
        np.cumsum(counts, out=ptr[1:])
        out = np.full((len(distinct), len(reg)), np.inf)
        frontier = np.empty(len(distinct))
        _nearest_rows(
            self.indptr,
            self.indices,
            self.weights,
            distinct,
            ptr,
            order.astype(np.int64),
            int(k),
            float(slack),
            out,
            frontier,
        )
        return distinct, out, frontier

    def connected(self, r1: int, r2: int) -> bool:
        """True if regions ``r1`` and ``r2`` (>= 0) lie in one component of the graph."""
        return bool(self.component[r1] == self.component[r2])

    def joins(self, a_idx: np.ndarray, b_idx: np.ndarray) -> bool:
        """False only if cells ``a_idx`` and ``b_idx`` (3,) are both traversable and lie in
        unconnected regions: then no grid path joins them."""
        ra, rb = (int(r) for r in self.region_of(np.stack([a_idx, b_idx])))
        return ra < 0 or rb < 0 or self.connected(ra, rb)
