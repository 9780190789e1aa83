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


class BoxGrid:
    def __init__(self, box: Box, cutoff: float, n: int, device: str, max_pair_distance: float | None = None):
        """cutoff: smallest cell edge [m]; max_pair_distance: the largest centre distance that
        must be resolved by the minimum image (default cutoff); it must stay below L/2."""
        if not np.isfinite(cutoff) or cutoff <= 0:
            raise InputError(f"neighbour cutoff must be positive, got {cutoff}")
        L = box.L
        reach = cutoff if max_pair_distance is None else float(max_pair_distance)
        for a in range(3):
            if box.periodic[a] and L[a] < 2.0 * reach:
                raise InputError(
                    f"periodic box edge {'xyz'[a]} = {L[a]:.4g} m is shorter than twice the interaction "
                    f"range {reach:.4g} m: enlarge the box or use fewer/smaller particles"
                )
        dims = np.maximum(1, np.floor(L / cutoff).astype(np.int64))
        # Cap the cell count near 2 N (bigger cells stay correct, they only hold more points).
        target = max(2 * n, 64)
        if np.prod(dims) > target:
            s = (np.prod(dims) / target) ** (1.0 / 3.0)
            dims = np.maximum(1, np.floor(dims / s).astype(np.int64))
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
