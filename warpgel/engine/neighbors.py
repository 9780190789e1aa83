"""NeighborList: the cell list, id-sorted candidate rows and the rebuild reference.

A pair (i, j) is a candidate when its surface gap is below skin + reach at the last rebuild.
Rebuilds happen when the flag is set: by an integrator (commit_position) once a particle
moved more than skin / 2 since the last one, or on request (every radius change requests
one: set_radii, grow_radii). Any pair touching (or
within reach) now was therefore a candidate at the last rebuild, and rows are id-sorted, so
when a rebuild happens never changes a force.

The rows are compact (CSR): row i is items[start[i] : start[i] + count[i]], and one flat
int32 array `items` holds all of them, so a row costs only its candidates. A rebuild counts
the rows, scans the counts into the starts (kernels/scan.py) and fills the rows
(kernels/neighbors.py).

Size of `items`: two entries per pair-table entry (`room`). Every candidate pair holds a
pair-table entry after a rebuild and appears in two rows, so rows that fit the pair table
fit `items`: the candidates share the pair table's headroom rule (1.2 x the entries in use
+ 64, grown at 85 %, from the second growth during a run on to 1.5 x: status.regrown_total)
and can run out of room only where the pair table would. The first host rebuild sizes
`items` so (`fit`; the constructor's `capacity` x N entries are a guess until then); after
that `items` grows with the pair table at the per-chunk check, and by the same rule should
its entries in use pass 85 % of it (status.CANDIDATE_ENTRIES). Rows keep their content, so
growth changes no result. A rebuild
that needs more entries than `items` has leaves every row empty and sets
status.CANDIDATE_OVERFLOW: a host rebuild then grows `items` and repeats itself, the check
of a run raises CapacityError (never a truncated row).

The cell list (warpgel.grid.CellList, compact: no per-cell capacity) has cells of edge
>= 2.2 r_max + skin + reach (room for 10 % radius growth before it must be remade).
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from ..errors import InputError
from ..grid import CellList
from .status import grown_total


class NeighborList:
    """Candidate rows in CSR form: start (N + 1,), count (N,) and items (entries,) int32,
    x_ref (positions at the last rebuild) and the rebuild flag int32[1] (1 = rebuild before
    the next force evaluation); skin, reach [m]; `capacity` sets the room before the first
    rebuild sizes `items`: capacity x N entries (the mean candidates per particle). `status`
    is the engine's status array (shared); `on_change()` is called whenever an array or the
    cell list is replaced (the owner drops its captured graphs and kernel structs)."""

    def __init__(self, box, n: int, device: str, *, skin: float, reach: float, capacity: int, status):
        from ..kernels.scan import scratch_size

        self.box = box
        self.n = int(n)
        self.device = device
        self.skin = float(skin)
        self.reach = float(reach)
        self.status = status
        self.start = wp.zeros(n + 1, dtype=wp.int32, device=device)
        self.count = wp.zeros(n, dtype=wp.int32, device=device)
        self.items = wp.full(int(capacity) * self.n, -1, dtype=wp.int32, device=device)
        self.block = wp.zeros(scratch_size(n), dtype=wp.int32, device=device)  # scan scratch
        self.total = wp.zeros(1, dtype=wp.int32, device=device)  # entries of the last rebuild
        self.sized = False  # items sized by a rebuild or a request (`fit` never shrinks it then)
        self.floor = 0  # entries asked for (resize)
        self.x_ref = wp.zeros(n, dtype=wp.vec3d, device=device)
        self.flag = wp.ones(1, dtype=wp.int32, device=device)
        self.host_request = True  # a host call asked for the rebuild (Simulation.run does it first)
        self.grid: CellList | None = None
        self._grid_rmax = -1.0
        self.rmax_seen = 0.0  # largest radius of the last ensure_grid [m]
        self._grid_args: tuple[float, float] | None = None
        self.on_change = lambda: None
        self.regrowths = 0  # growths of `items` at the per-chunk check (status.regrown_total)
        # neighbour-cell columns per thread of the count pass (kernels/neighbors.py): one
        # on the GPU (nine short threads per particle), all nine on the CPU
        self.count_columns = 9 if wp.get_device(device).is_cpu else 1

    @property
    def entries(self) -> int:
        """Room for candidate entries (all rows together)."""
        return int(self.items.shape[0])

    @property
    def capacity(self) -> int:
        """Room for candidates per particle (mean, rounded up): entries / N."""
        return int(math.ceil(self.entries / self.n))

    def struct(self):
        """The kernels' Candidates struct (references to these arrays)."""
        from ..kernels.tables import Candidates

        c = Candidates()
        c.start, c.count, c.items, c.x_ref = self.start, self.count, self.items, self.x_ref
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
    def _replace_items(self, size: int) -> None:
        """`items` with `size` entries, those in use (start[N] of them) kept, -1 after."""
        used = min(int(self.start.numpy()[self.n]), self.entries, size)
        new = wp.full(size, -1, dtype=wp.int32, device=self.device)
        if used:
            wp.copy(new, self.items, count=used)
        self.items = new
        self.on_change()

    def grow(self, size: int) -> None:
        """Enlarge `items` to `size` entries (rows kept: no rebuild needed)."""
        if int(size) > self.entries:
            self._replace_items(int(size))

    def room(self, pairs: int) -> int:
        """The entries `items` keeps for a pair table of `pairs` entries: two per entry (every
        candidate pair the table can hold, in both rows), at least the requested floor."""
        return max(2 * int(pairs), self.floor)

    def resize(self, capacity: int) -> None:
        """Room for at least `capacity` candidates per particle from now on (capacity x N
        entries; rows kept); a rebuild is requested."""
        capacity = int(capacity)
        if capacity < self.capacity:
            raise InputError(f"the neighbour rows can only grow ({self.capacity} -> {capacity} per particle)")
        self.floor = max(self.floor, capacity * self.n)
        self.sized = True
        self.grow(self.floor)
        self.request()

    def fit(self, status, pairs: int) -> bool:
        """After a host rebuild, with a pair table of `pairs` entries: if the candidates did
        not fit (CANDIDATE_OVERFLOW), grow `items` (to room(pairs), at least 1.2 x the
        entries needed + 64), clear the flag, uncount the rebuild and return True (repeat
        it). Else grow `items` to room(pairs); the first rebuild also shrinks it to that
        (the constructor's `capacity` was a guess)."""
        from ..kernels.status import CANDIDATE_OVERFLOW, REBUILDS

        s = status.read()
        need = int(s[CANDIDATE_OVERFLOW])
        if need == 0:
            size = max(self.room(pairs), int(self.total.numpy()[0]))
            if not self.sized and size < self.entries:
                self._replace_items(size)
            self.grow(size)
            self.sized = True
            return False
        self.grow(max(self.room(pairs), grown_total(need)))
        status.array[CANDIDATE_OVERFLOW : CANDIDATE_OVERFLOW + 1].fill_(0)
        status.array[REBUILDS : REBUILDS + 1].fill_(int(s[REBUILDS]) - 1)
        return True

    def host_rows(self) -> list[np.ndarray]:
        """Row i of every particle i (host copies of its entries: pair ids, in partner-id
        order; tests and tools)."""
        start, count, items = self.start.numpy(), self.count.numpy(), self.items.numpy()
        return [items[b : b + c] for b, c in zip(start[:-1], count, strict=True)]

    def reorder(self, order: np.ndarray) -> None:
        """Store the row of the particle now at order[k] at k (host work: a re-sort); rows
        keep their content."""
        start, count, items = self.start.numpy(), self.count.numpy(), self.items.numpy()
        cnt = count[order]
        new_start = np.zeros(self.n + 1, dtype=np.int32)
        np.cumsum(cnt, out=new_start[1:])
        first = np.repeat(start[:-1][order] - new_start[:-1], cnt)
        idx = first + np.arange(int(new_start[-1]))
        new_items = items.copy()
        new_items[: len(idx)] = items[idx]
        self.start.assign(new_start)
        self.count.assign(cnt)
        self.items.assign(new_items)

    def build(self, ctx) -> None:
        """Rebuild now (device work only, capturable): bin the particles, count the
        candidates (gap < skin + reach) of every row, scan the counts into row starts, fill
        the rows (id-sorted), store the reference state, clear the flag."""
        from ..kernels import neighbors as nb
        from ..kernels import scan

        g, dev = self.grid, self.device
        g.build(ctx.particles.x, ctx.status)
        args = [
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
        ]
        wp.launch(nb.clear_candidates, self.n, inputs=[ctx.candidates], device=dev)
        columns = self.count_columns
        threads = self.n * (9 // columns)
        wp.launch(nb.count_candidates, threads, inputs=[*args[:-1], columns], device=dev)
        scan.exclusive_scan(self.start, self.n, self.block, self.total, 0, dev)
        wp.launch(nb.fill_candidates, self.n, inputs=args, device=dev)
        wp.launch(
            nb.reset_reference,
            self.n,
            inputs=[ctx.particles, ctx.candidates, self.flag, ctx.status],
            device=dev,
        )
