"""NeighborList: the cell list, id-sorted candidate rows and the rebuild reference.

A pair (i, j) is a candidate when its surface gap is below skin + reach at the last rebuild.
Rebuilds happen when the flag is set: by an integrator (commit_position) once a particle
moved more than skin / 2 since the last one, or on request (every radius change requests
one: set_radii, grow_radii). Any pair touching (or
within reach) now was therefore a candidate at the last rebuild, and rows are id-sorted, so
when a rebuild happens never changes a force.

The cell list (warpgel.grid.CellList, compact: no per-cell capacity) has cells of edge
>= 2.2 r_max + skin + reach (room for 10 % radius growth before it must be remade); the
candidate rows grow at the per-chunk check (`resize`, padding at the row end with -1: rows
keep their content, so growth changes no result).
"""

from __future__ import annotations

import warp as wp

from ..errors import InputError
from ..grid import CellList


class NeighborList:
    """Candidate rows (N, capacity) int32 with count (N,), x_ref (positions at the last
    rebuild) and the rebuild flag int32[1] (1 = rebuild before the next force
    evaluation); skin, reach [m]. `status` is the engine's status array (shared);
    `on_change()` is called whenever an array or the cell list is replaced (the owner drops
    its captured graphs and kernel structs)."""

    def __init__(self, box, n: int, device: str, *, skin: float, reach: float, capacity: int, status):
        self.box = box
        self.n = int(n)
        self.device = device
        self.skin = float(skin)
        self.reach = float(reach)
        self.status = status
        self.rows = wp.full((n, int(capacity)), -1, dtype=wp.int32, device=device)
        self.count = wp.zeros(n, dtype=wp.int32, device=device)
        self.x_ref = wp.zeros(n, dtype=wp.vec3d, device=device)
        self.flag = wp.ones(1, dtype=wp.int32, device=device)
        self.host_request = True  # a host call asked for the rebuild (Simulation.run does it first)
        self.grid: CellList | None = None
        self._grid_rmax = -1.0
        self.rmax_seen = 0.0  # largest radius of the last ensure_grid [m]
        self._grid_args: tuple[float, float] | None = None
        self.on_change = lambda: None

    @property
    def capacity(self) -> int:
        return int(self.rows.shape[1])

    def struct(self):
        """The kernels' Candidates struct (references to these arrays)."""
        from ..kernels.tables import Candidates

        c = Candidates()
        c.rows, c.count, c.x_ref = self.rows, self.count, self.x_ref
        return c

    def request(self) -> None:
        """Rebuild before the next force evaluation."""
        self.flag.fill_(1)
        self.host_request = True

    def pending(self) -> bool:
        """A rebuild is pending (host read)."""
        return int(self.flag.numpy()[0]) != 0

    # ------------------------------------------------------------------ cell list
    def ensure_grid(self, radius: wp.array | None, x: wp.array, rmax: float | None = None) -> bool:
        """Remake the cell list if the largest radius [m] (of `radius`, or `rmax` when given:
        no device read) outgrew it; True if it was remade."""
        rmax = float(radius.numpy().max()) if rmax is None else float(rmax)
        self.rmax_seen = rmax
        if self.grid is not None and rmax <= self._grid_rmax:
            return False
        # allow some growth before the grid must be remade (void growth)
        self._grid_rmax = rmax * 1.1
        cutoff = 2.0 * self._grid_rmax + self.skin + self.reach
        self.new_grid(x, cutoff, max_pair_distance=2.0 * rmax + self.skin + self.reach)
        return True

    def new_grid(self, x: wp.array, cutoff=None, max_pair_distance=None):
        """A new cell list (same cutoffs unless given); resets status[CELL_OCCUPANCY] and
        requests a rebuild."""
        from ..kernels.status import CELL_OCCUPANCY

        if cutoff is None:
            cutoff, max_pair_distance = self._grid_args
        self.grid = CellList(self.box, cutoff, self.n, self.device, max_pair_distance=max_pair_distance)
        self._grid_args = (cutoff, max_pair_distance)
        self.status[CELL_OCCUPANCY : CELL_OCCUPANCY + 1].fill_(0)
        self.request()
        self.on_change()

    # ------------------------------------------------------------------ rows
    def resize(self, capacity: int) -> None:
        """Enlarge the rows to `capacity` (content kept, -1 padding) and request a rebuild."""
        from .contacts import padded

        capacity = int(capacity)
        if capacity < self.capacity:
            raise InputError(f"the neighbour rows can only grow ({self.capacity} -> {capacity})")
        if capacity > self.capacity:
            self.rows = padded(self.rows, capacity, -1)
            self.request()
            self.on_change()

    def build(self, ctx) -> None:
        """Rebuild now (device work only, capturable): bin the particles, fill the candidate
        rows (gap < skin + reach), store the reference state, clear the flag."""
        from ..kernels import neighbors as nb

        g = self.grid
        g.build(ctx.particles.x, ctx.status)
        wp.launch(
            nb.build_candidates,
            self.n,
            inputs=[
                g.cell_end,
                g.cell_items,
                g.dims_v,
                g.inv_cell,
                ctx.particles,
                ctx.candidates,
                ctx.L,
                ctx.periodic,
                float(self.skin + self.reach),
                ctx.status,
            ],
            device=self.device,
        )
        wp.launch(
            nb.reset_reference,
            self.n,
            inputs=[ctx.particles, ctx.candidates, self.flag, ctx.status],
            device=self.device,
        )
