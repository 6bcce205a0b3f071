"""The paper's 3D grid environment model (section 3): cubes of side ``cell`` whose centres are
the torch's possible footholds, labelled free or obstacle against the workpiece triangles.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from weldpath.environment.labelling import BLOCKED, NEAR, OBSTACLE, SEALED, label_cells, mark_sealed
from weldpath.errors import GridTooLargeError, ParameterError
from weldpath.util.builder import check_types
from weldpath.util.limits import MAX_COORD

log = logging.getLogger(__name__)

Rule = Literal["distance", "paper"]
#: Range of cell and clearance, mm: below 1 µm or above 10 m no grid makes sense, and these
#: limits keep every index and distance computation far from overflow.
MIN_CELL = 1e-3
MAX_LENGTH = 1e4
#: Cells per axis at most (int32 indices in the kernels).
MAX_AXIS_CELLS = 2**31 - 1
RULES: tuple[str, ...] = ("distance", "paper")


@dataclass(frozen=True)
class GridParams:
    """Parameters of the grid model (paper section 3).

    Attributes
    ----------
    cell
        Cube side in mm. Paper section 3 step 2: 5 mm, just above the 4.48 mm electrode diameter.
    clearance
        A cube centre closer than this to the workpiece is an obstacle (paper: "the vertical
        length is less than 5 mm").
    rule
        ``"paper"``: the paper's rule, the centre's projection must fall inside a triangle and its
        perpendicular distance be below the clearance. ``"distance"`` (default): the true
        point-to-triangle distance is below the clearance; the paper's rule leaves centres near
        triangle edges free although they are close to the metal (see docs/grid-model.md).
    bounds
        Optional crop ``(xmin, ymin, zmin, xmax, ymax, zmax)`` in mm. Default: the box around all
        meshes and joints grown by ``clearance + margin_cells * cell`` on every side.
    margin_cells
        Free cells added round the default bounds so paths can pass round the outside.
    max_memory_bytes
        Refuse to build grids whose estimated peak memory is above this (default 4 GiB).
    """

    cell: float = 5.0
    clearance: float = 5.0
    rule: Rule = "distance"
    bounds: tuple[float, float, float, float, float, float] | None = None
    margin_cells: int = 2
    max_memory_bytes: int = 4 * 2**30

    def __post_init__(self) -> None:
        # Every number here reaches Numba kernels: validate type, finiteness and range first.
        check_types(self)
        if not MIN_CELL <= self.cell <= MAX_LENGTH:
            raise ParameterError(
                f"cell must be a positive length in mm, from {MIN_CELL:g} to "
                f"{MAX_LENGTH:g}, got {self.cell}"
            )
        if not 0 <= self.clearance <= MAX_LENGTH:
            raise ParameterError(
                f"clearance must be between 0 and {MAX_LENGTH:g} mm, got {self.clearance}"
            )
        if self.max_memory_bytes < 1:
            raise ParameterError(
                f"max_memory_bytes must be a positive integer, got {self.max_memory_bytes!r}"
            )
        if self.bounds is not None:
            b = self.bounds
            if not all(abs(v) <= MAX_COORD for v in b):
                raise ParameterError(
                    "bounds must be six finite numbers xmin,ymin,zmin,xmax,ymax,zmax"
                )
            if not (b[0] < b[3] and b[1] < b[4] and b[2] < b[5]):
                raise ParameterError(f"bounds must have min < max on every axis, got {b}")
        if self.margin_cells < 0:
            raise ParameterError("margin_cells must be >= 0")

    @property
    def band(self) -> float:
        """Radius within which a free cell is NEAR: a grid move of up to a body diagonal
        (``cell * sqrt(3)``) between two cells at least this far from the mesh keeps the whole
        segment at least ``clearance`` away (distance is 1-Lipschitz; parallelogram law)."""
        return math.sqrt(self.clearance**2 + 0.75 * self.cell**2)


@dataclass(frozen=True)
class VoxelGrid:
    """A labelled voxel grid.

    Attributes
    ----------
    flags
        (nx, ny, nz) uint8 bit flags per cell: OBSTACLE, NEAR, SEALED (see ``labelling``).
    origin
        (3,) float: world position (mm) of the centre of cell (0, 0, 0).
    cell, clearance, rule
        As in :class:`GridParams`.
    """

    flags: np.ndarray
    origin: np.ndarray
    cell: float
    clearance: float
    rule: str
    build_time_s: float = 0.0
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(v) for v in self.flags.shape)  # type: ignore[return-value]

    @property
    def n_cells(self) -> int:
        return int(self.flags.size)

    @property
    def obstacle_cells(self) -> int:
        return int(np.count_nonzero(self.flags & OBSTACLE))

    @property
    def free_cells(self) -> int:
        return self.n_cells - self.obstacle_cells

    @property
    def sealed_cells(self) -> int:
        return int(np.count_nonzero(self.flags & SEALED))

    def obstacle_mask(self) -> np.ndarray:
        """(nx, ny, nz) bool: obstacle cells."""
        return (self.flags & OBSTACLE) != 0

    def traversable_mask(self) -> np.ndarray:
        """(nx, ny, nz) bool: free cells reachable from outside the part (torch may go)."""
        return (self.flags & BLOCKED) == 0

    def index_to_world(self, idx: np.ndarray) -> np.ndarray:
        """Cell indices (..., 3) int -> centre positions (..., 3) float mm."""
        return self.origin + np.asarray(idx, dtype=np.float64) * self.cell

    def world_to_index(self, xyz: np.ndarray) -> np.ndarray:
        """World positions (..., 3) mm -> index (..., 3) int64 of the cell containing each point
        (not clipped: may lie outside the grid)."""
        return np.rint((np.asarray(xyz, dtype=np.float64) - self.origin) / self.cell).astype(
            np.int64
        )

    def contains_index(self, idx: np.ndarray) -> np.ndarray:
        """Bool (...,): index lies inside the grid."""
        idx = np.asarray(idx)
        return np.all((idx >= 0) & (idx < np.array(self.shape)), axis=-1)

    @property
    def upper(self) -> np.ndarray:
        """(3,) world position of the centre of the last cell."""
        return self.origin + (np.array(self.shape) - 1) * self.cell


def grid_frame(
    points_bounds: np.ndarray, params: GridParams
) -> tuple[np.ndarray, tuple[int, int, int]]:
    """Origin (centre of cell 0) and shape of the grid for the given (2, 3) content bounds."""
    if params.bounds is not None:
        lo = np.array(params.bounds[:3])
        hi = np.array(params.bounds[3:])
    else:
        grow = params.clearance + params.margin_cells * params.cell
        lo = points_bounds[0] - grow
        hi = points_bounds[1] + grow
    # Cell centres sit on the global lattice k * cell, so cropping never shifts cells.
    first = np.floor(lo / params.cell + 0.5)
    last = np.floor(hi / params.cell + 0.5)
    count = last - first + 1  # float: checked before it becomes an integer
    if not np.isfinite(count).all() or (count > MAX_AXIS_CELLS).any():
        cells = float(np.prod(np.maximum(count, 1.0)))
        raise GridTooLargeError(
            f"grid of about {cells:.3g} cells ({' x '.join(f'{c:.3g}' for c in count)}) at "
            f"cell {params.cell:g} mm: far too large; use a larger cell or crop with --bounds",
            int(min(cells * 6, 2**62)),
            params.max_memory_bytes,
        )
    shape = np.maximum(1, count.astype(np.int64))
    origin = first * params.cell
    return origin, (int(shape[0]), int(shape[1]), int(shape[2]))


def estimate_memory(shape: tuple[int, int, int]) -> int:
    """Peak bytes of a grid of ``shape`` and its coarse level: 1 byte of flags and 1 of
    coarse labels per cell (sealing closed sections keeps a few words per run of free cells,
    not per cell: :func:`~weldpath.environment.labelling.mark_sealed`)."""
    return 2 * shape[0] * shape[1] * shape[2]


def build_grid(triangles: np.ndarray, content_bounds: np.ndarray, params: GridParams) -> VoxelGrid:
    """Label every cell of the grid spanning ``content_bounds`` (2, 3) against ``triangles``.

    Free cells that are not connected (6-neighbourhood) to the grid boundary are marked SEALED:
    they lie inside a closed solid and the torch cannot reach them.
    """
    t0 = time.perf_counter()
    origin, shape = grid_frame(content_bounds, params)
    need = estimate_memory(shape)
    if need > params.max_memory_bytes:
        raise GridTooLargeError(
            f"grid of {shape[0]} x {shape[1]} x {shape[2]} = {math.prod(shape):,} cells would need "
            f"about {need / 2**30:.2f} GiB (limit {params.max_memory_bytes / 2**30:.2f} GiB); "
            "use a larger cell, crop with --bounds, or raise --max-memory",
            need,
            params.max_memory_bytes,
        )
    flags = np.zeros(shape, dtype=np.uint8)
    tri = np.ascontiguousarray(triangles, dtype=np.float64)
    label_cells(
        tri,
        flags,
        origin,
        float(params.cell),
        float(params.clearance),
        float(params.band),
        params.rule == "paper",
    )
    t_label = time.perf_counter() - t0
    sealed = mark_sealed(flags)
    elapsed = time.perf_counter() - t0
    log.info("grid %s built in %.3f s (%d sealed cells)", shape, elapsed, sealed)
    stats = {
        "label_time_s": t_label,
        "sealed_cells": float(sealed),
        "near_cells": float(np.count_nonzero(flags & NEAR)),
    }
    return VoxelGrid(
        flags, origin, float(params.cell), float(params.clearance), params.rule, elapsed, stats
    )
