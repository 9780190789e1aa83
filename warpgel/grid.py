"""A periodic-box-commensurate hash grid (warp.HashGrid in scaled coordinates).

Cells are boxes of edge h_a = L_a / dim_a with dim_a = floor(L_a / cutoff) (at least 1), so
dim_a * h_a == L_a exactly on every axis and the grid's modulo wrap coincides with the
periodic box even for rectangular boxes. Points are scaled by 1/h_a per axis (one unit per
cell) before building; queries use the scaled position and a radius of 1 (one cell), i.e.
they visit the 3x3x3 block of cells around a point. Any pair closer than `cutoff` in real
space lies within that block.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .box import Box
from .errors import InputError

MAX_SPAN = 1e12  # largest box edge / cutoff: float64 positions resolve 1e-4 of a contact there


def cell_dims(box: Box, cutoff: float, max_pair_distance: float | None, target: int) -> np.ndarray:
    """Cells per axis: dims_a = floor(L_a / cutoff) (>= 1), coarsened to at most about
    `target` cells (bigger cells stay correct, they only hold more points). Checks that every
    periodic edge is at least twice `max_pair_distance` (default cutoff), as the minimum image
    requires, and that no edge exceeds MAX_SPAN cutoffs (counted in float64: no overflow)."""
    if not np.isfinite(cutoff) or cutoff <= 0:
        raise InputError(f"neighbour cutoff must be positive, got {float(cutoff):.6g}")
    L = box.L
    reach = cutoff if max_pair_distance is None else float(max_pair_distance)
    for a in range(3):
        if box.periodic[a] and L[a] < 2.0 * reach:
            raise InputError(
                f"periodic box edge {'xyz'[a]} = {L[a]:.4g} m is shorter than twice the interaction "
                f"range {reach:.4g} m: enlarge the box or use fewer/smaller particles"
            )
    ratio = L / cutoff
    if not np.all(np.isfinite(ratio)) or ratio.max() > MAX_SPAN:
        raise InputError(
            f"box edge {L.max():.4g} m is {ratio.max():.3g} times the neighbour cutoff {cutoff:.4g} m "
            f"(at most {MAX_SPAN:.0e}): float64 positions cannot resolve contacts there; "
            "shrink the box or check its units"
        )
    dims = np.maximum(1.0, np.floor(ratio))
    target = max(1, int(target))
    if np.prod(dims) > target:
        s = (np.prod(dims) / target) ** (1.0 / 3.0)
        dims = np.maximum(1.0, np.floor(dims / s))
    for _ in range(3):  # axes clipped at one cell: share the coarsening among the others
        if np.prod(dims) <= target:
            break
        big = dims > 1
        s = (np.prod(dims) / target) ** (1.0 / big.sum())
        dims = np.where(big, np.maximum(1.0, np.floor(dims / s)), dims)
    return dims.astype(np.int64)


class BoxGrid:
    def __init__(self, box: Box, cutoff: float, n: int, device: str, max_pair_distance: float | None = None):
        """cutoff: smallest cell edge [m]; max_pair_distance: the largest centre distance that
        must be resolved by the minimum image (default cutoff); it must stay below L/2."""
        L = box.L
        dims = cell_dims(box, cutoff, max_pair_distance, max(2 * n, 64))
        self.dims = tuple(int(d) for d in dims)
        self.cell = L / dims
        self.inv_cell = wp.vec3d(*(1.0 / self.cell))
        self.cutoff = float(cutoff)
        self.device = device
        self.grid = wp.HashGrid(*self.dims, device=device, dtype=wp.float64)
        self.scaled = wp.empty(n, dtype=wp.vec3d, device=device)
        self.grid.reserve(n)

    def build(self, x: wp.array) -> None:
        from warpgel.kernels.space import scale_points

        wp.launch(scale_points, dim=x.shape[0], inputs=[x, self.inv_cell, self.scaled], device=self.device)
        self.grid.build(self.scaled, 1.0)

    @property
    def id(self):
        return self.grid.id


class CellList:
    """The engine's neighbour grid: a compact cell list (a counting sort) that CUDA graphs can
    capture.

    Cells have edges h_a = L_a / dims_a >= cutoff (dims_a = floor(L_a / cutoff), the total
    capped near N cells), so a pair closer than `cutoff` lies in the 3x3x3 block of cells
    around either particle. A build counts the particles of each cell (integer atomics),
    scans the counts (kernels/scan.py) and scatters the ids cell by cell into `cell_items`:
    `cell_end[c]` is the end of cell c's ids (its start is `cell_end[c - 1]`, 0 for c = 0).
    No cell has a capacity, so none can overflow: 4 (2 cells + N) bytes in all.
    `cell_items` has N + 1 entries: once the candidate rows are built its ids are spent and
    the engine's pair-table update uses it as scratch (warpgel/engine/contacts.py). The bin
    kernel records the highest occupancy in status[CELL_OCCUPANCY] (a diagnostic). The
    order of ids inside a cell depends on atomics, but candidate rows are sorted by id, so
    forces never do.
    """

    def __init__(
        self,
        box: Box,
        cutoff: float,
        n: int,
        device: str,
        max_pair_distance: float | None = None,
    ):
        from warpgel.kernels.scan import scratch_size

        L = box.L
        dims = cell_dims(box, cutoff, max_pair_distance, max(n, 27))
        self.dims = tuple(int(d) for d in dims)
        self.n_cells = int(np.prod(dims))
        self.cell = L / dims
        self.inv_cell = wp.vec3d(*(1.0 / self.cell))
        self.dims_v = wp.vec3i(*self.dims)
        self.periodic_v = wp.vec3i(*(int(p) for p in box.periodic))
        self.cutoff = float(cutoff)
        self.device = device
        self.cell_end = wp.zeros(self.n_cells + 1, dtype=wp.int32, device=device)
        # (N + 1,): after the candidate build the engine's pair-table update uses it as scratch
        self.cell_items = wp.full(int(n) + 1, -1, dtype=wp.int32, device=device)
        self.block_sums = wp.zeros(scratch_size(self.n_cells), dtype=wp.int32, device=device)
        self.total = wp.zeros(1, dtype=wp.int32, device=device)

    def build(self, x: wp.array, status: wp.array) -> None:
        """Bin the positions (device work only, capturable): count, scan, scatter."""
        from warpgel.kernels import neighbors as nb
        from warpgel.kernels import scan

        d, nc = self.device, self.n_cells
        cell = [self.inv_cell, self.dims_v, self.periodic_v]
        wp.launch(nb.clear_cells, nc + 1, inputs=[self.cell_end], device=d)
        wp.launch(nb.count_cells, x.shape[0], inputs=[x, *cell, self.cell_end, status], device=d)
        scan.exclusive_scan(self.cell_end, nc, self.block_sums, self.total, 0, d)
        wp.launch(nb.scatter_cells, x.shape[0], inputs=[x, *cell, self.cell_end, self.cell_items], device=d)

    @property
    def nbytes(self) -> int:
        arrays = (self.cell_end, self.cell_items, self.block_sums, self.total)
        return sum(a.capacity for a in arrays)
