"""ContactTable: the pair table (history once per pair), the slot rows and contact bonds.

Device arrays (kernels.tables.ContactRows): pair entries pa, pb (the canonical pair
(min id, max id), -1 = free entry), fs (shear force on pa [N]), state (bits of
kernels/contacts.py); slot rows slot[N, slots] (pair ids of each particle's open contacts in
the order they opened, -1 free); touched[N]. One step evaluates each pair once
(kernels.contacts.pair_forces) and gathers per particle in slot order (gather_contacts).
A neighbour rebuild frees closed entries and enters the new candidate pairs
(`update`, kernels/pairtable.py); open contacts keep their pair id, so no history moves.

Growth: slot rows are padded at their end with free slots (`resize`); claim_slot always takes
the first free slot, so a slot beyond the old row end is only ever taken where the old table
would have overflowed (and raised): growth changes no result. The pair table grows at the
per-chunk check (`grow_pairs`): entries keep their ids, and since no force depends on where
a pair is stored, that changes no result either.

The host views (`mirror`, and `partner`, `fs`, `bond`) give the (N, slots) mirror-row layout
of the checkpoints: row i, slot s -> the partner, the shear force on the lower-id particle
and the bond flag of the contact in slot[i, s]; `load_mirror` converts it back.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from ..errors import InputError
from .status import grown_total

PAIRS_PER_PARTICLE = 4  # initial pair-table entries per particle (the table grows by itself)


def padded(old: wp.array, slots: int, fill) -> wp.array:
    """A (N, slots) copy of the (N, s) array `old` (s <= slots), padded with `fill`."""
    new = wp.full((old.shape[0], slots), fill, dtype=old.dtype, device=old.device)
    if old.shape[1]:
        wp.copy(new[:, : old.shape[1]], old)
    return new


def extended(old: wp.array, size: int, fill) -> wp.array:
    """A copy of the 1-d array `old` extended to `size` entries with `fill`."""
    new = wp.full(size, fill, dtype=old.dtype, device=old.device)
    if old.shape[0]:
        wp.copy(new[: old.shape[0]], old)
    return new


class ContactTable:
    """Pair table and slot rows of N particles (`slots` per row) on one device."""

    def __init__(self, n: int, slots: int, device: str, pairs: int | None = None):
        from ..kernels.scan import scratch_size

        self.n = int(n)
        self.device = device
        size = int(pairs) if pairs is not None else PAIRS_PER_PARTICLE * self.n + 64
        self.slot = wp.full((n, slots), -1, dtype=wp.int32, device=device)
        self.fill = wp.zeros(n, dtype=wp.int32, device=device)
        self.pair_a = wp.full(size, -1, dtype=wp.int32, device=device)
        self.pair_b = wp.full(size, -1, dtype=wp.int32, device=device)
        self.pair_fs = wp.zeros(size, dtype=wp.vec3d, device=device)
        self.pair_state = wp.zeros(size, dtype=wp.int8, device=device)
        self.touched = wp.zeros(n, dtype=wp.int8, device=device)
        # rebuild scratch: scan levels, free entries per block of the pair table, totals (need,
        # free); the per-particle counts / prefix sums use the cell list's id array, free once
        # the candidate rows are built (`update`)
        self.block_n = wp.zeros(scratch_size(n), dtype=wp.int32, device=device)
        self._pair_scratch(size)
        self.totals = wp.zeros(2, dtype=wp.int32, device=device)
        self.on_change = lambda: None  # called when the arrays are replaced (growth)
        self.regrowths = 0  # growths at the per-chunk check (status.regrown_total)

    @property
    def slots(self) -> int:
        return int(self.slot.shape[1])

    @property
    def pair_capacity(self) -> int:
        return int(self.pair_a.shape[0])

    def struct(self):
        """The kernels' ContactRows struct (references to these arrays)."""
        from ..kernels.tables import ContactRows

        c = ContactRows()
        c.slot, c.fill, c.pa, c.pb = self.slot, self.fill, self.pair_a, self.pair_b
        c.fs, c.state, c.touched = self.pair_fs, self.pair_state, self.touched
        return c

    # ------------------------------------------------------------------ growth
    def resize(self, slots: int, dependents=()) -> None:
        """Enlarge the slot rows to `slots` keeping every entry (module docstring); then
        `resize(slots)` of every dependent that has one (force terms with per-slot state)."""
        slots = int(slots)
        if slots < self.slots:
            raise InputError(f"the contact table can only grow ({self.slots} -> {slots} slots)")
        if slots == self.slots:
            return
        self.slot = padded(self.slot, slots, -1)
        self.on_change()
        for d in dependents:
            hook = getattr(d, "resize", None)
            if callable(hook):
                hook(slots)

    def _pair_scratch(self, size: int) -> None:
        """Scan scratch for a pair table of `size` entries: free entries per block (+ total)
        and the scan's levels."""
        from ..kernels.scan import n_blocks, scratch_size

        self.block_p = wp.zeros(n_blocks(size) + 1, dtype=wp.int32, device=self.device)
        self.scan_p = wp.zeros(scratch_size(n_blocks(size)), dtype=wp.int32, device=self.device)

    def grow_pairs(self, size: int) -> None:
        """Enlarge the pair table to `size` entries (ids kept, new entries free)."""
        size = int(size)
        if size <= self.pair_capacity:
            return
        self.pair_a = extended(self.pair_a, size, -1)
        self.pair_b = extended(self.pair_b, size, -1)
        self.pair_fs = extended(self.pair_fs, size, wp.vec3d(0.0, 0.0, 0.0))
        self.pair_state = extended(self.pair_state, size, 0)
        self._pair_scratch(size)
        self.on_change()

    def fit_pairs(self, status) -> bool:
        """After a host rebuild: if new pairs found no free entry (PAIR_OVERFLOW), grow the
        pair table, clear the flag, uncount the rebuild and return True (repeat it)."""
        from ..kernels.status import PAIR_OVERFLOW, REBUILDS

        s = status.read()
        if s[PAIR_OVERFLOW] == 0:
            return False
        self.grow_pairs(grown_total(self.pair_capacity + int(s[PAIR_OVERFLOW])))
        status.array[PAIR_OVERFLOW : PAIR_OVERFLOW + 1].fill_(0)
        status.array[REBUILDS : REBUILDS + 1].fill_(int(s[REBUILDS]) - 1)
        return True

    # ------------------------------------------------------------------ rebuild
    def update(self, ctx, offsets: wp.array) -> None:
        """The pair-table part of a neighbour rebuild (device work only, capturable): called
        after the candidate rows were filled with sorted partner ids; leaves them holding
        pair ids (kernels/pairtable.py). `offsets`: int32 (N + 1,) scratch (the cell list's
        id array, not read again before the next rebuild bins the particles anew)."""
        from ..kernels import pairtable as kp
        from ..kernels import scan

        C, N, dev = ctx.contacts, ctx.candidates, self.device
        p, n = self.pair_capacity, self.n
        wp.launch(kp.release_pairs, p, inputs=[C], device=dev)
        wp.launch(kp.mark_open, n, inputs=[N, C, offsets], device=dev)
        scan.exclusive_scan(offsets, n, self.block_n, self.totals, kp.NEED, dev)
        nb = self.block_p.shape[0] - 1
        wp.launch(kp.free_block_counts, nb, inputs=[C, self.block_p], device=dev)
        scan.exclusive_scan(self.block_p, nb, self.scan_p, self.totals, kp.FREE, dev)
        wp.launch(kp.free_block_ranks, nb, inputs=[C, self.block_p], device=dev)
        wp.launch(kp.allocate_pairs, p, inputs=[N, C, offsets, self.totals, ctx.status], device=dev)
        wp.launch(kp.convert_lower, n, inputs=[N, C, offsets], device=dev)
        wp.launch(kp.decode_upper, n, inputs=[N, offsets], device=dev)

    # ------------------------------------------------------------------ host views
    def mirror(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(partner (N, slots) int32, fs (N, slots, 3) float64, bond (N, slots) int8): the
        mirror-row layout (module docstring), one kernel and three copies."""
        from ..kernels import contacts as kc

        shape = (self.n, self.slots)
        part = wp.empty(shape, dtype=wp.int32, device=self.device)
        fs = wp.empty(shape, dtype=wp.vec3d, device=self.device)
        bond = wp.empty(shape, dtype=wp.int8, device=self.device)
        wp.launch(kc.mirror_rows, self.n, inputs=[self.struct(), part, fs, bond], device=self.device)
        return part.numpy(), fs.numpy().astype(np.float64), bond.numpy()

    partner = property(lambda self: wp.array(self.mirror()[0], dtype=wp.int32, device=self.device))
    fs = property(lambda self: wp.array(self.mirror()[1], dtype=wp.vec3d, device=self.device))
    bond = property(lambda self: wp.array(self.mirror()[2], dtype=wp.int8, device=self.device))

    def load_mirror(self, partner, fs, bond) -> None:
        """Replace every contact by those of the mirror rows (a checkpoint; host work): one
        pair entry per contact, in row-major order of its lower-id slot; every slot keeps its
        position. Candidate pairs enter at the next rebuild (request one)."""
        from .mirror import from_mirror

        part = np.asarray(partner, dtype=np.int32)
        if part.shape != (self.n, self.slots):
            raise InputError(
                f"checkpoint array partner has shape {part.shape}, expected {(self.n, self.slots)}"
            )
        slot, a, b, f, st = from_mirror(part, np.asarray(fs, dtype=np.float64), np.asarray(bond))
        if len(a) > self.pair_capacity:
            self.grow_pairs(grown_total(len(a)))
        size = self.pair_capacity
        pad = size - len(a)
        self.slot.assign(slot)
        used = slot >= 0
        self.fill.assign(np.where(used.any(axis=1), slot.shape[1] - np.argmax(used[:, ::-1], axis=1), 0))
        self.pair_a.assign(np.concatenate([a, np.full(pad, -1, np.int32)]))
        self.pair_b.assign(np.concatenate([b, np.full(pad, -1, np.int32)]))
        self.pair_fs.assign(np.concatenate([f, np.zeros((pad, 3))]))
        self.pair_state.assign(np.concatenate([st, np.zeros(pad, np.int8)]))
        self.touched.zero_()

    # ------------------------------------------------------------------ bonds
    def n_bonds(self) -> int:
        """Number of intact bonds (one host copy of the pair states)."""
        st = self.pair_state.numpy()
        return int(np.count_nonzero((st & 3) == 3))  # OPEN | BONDED

    def bonds(self, rows=None) -> np.ndarray:
        """Intact bonds as (M, 2) int32 pairs (i < j), in row-major slot order of i (of the
        mirror rows `rows`, default `mirror()`)."""
        part, _, b = self.mirror() if rows is None else rows
        i, s = np.nonzero((b != 0) & (part >= 0))
        j = part[i, s]
        keep = i < j
        return np.stack([i[keep], j[keep]], axis=1).astype(np.int32)

    def bond_pairs(self, pairs, status: wp.array, order=None) -> bool:
        """Bond the listed pairs (M, 2) at any distance (slots claimed in both rows); False
        when there was nothing to bond.

        Pairs without an entry get one (the lowest free ids, in sorted pair order). One launch
        per "colour" (a batch of pairs sharing no particle), so that no two threads write the
        same row; pairs are taken in sorted order, so the slots do not depend on the order
        they were listed in (`order`: a key per pair that replaces the sorted order)."""
        from ..kernels import contacts as kc

        p = np.asarray(pairs, dtype=np.int32).reshape(-1, 2)
        if p.size == 0:
            return False
        if p.min() < 0 or p.max() >= self.n or np.any(p[:, 0] == p[:, 1]):
            raise InputError("bond pairs must be distinct particle indices in [0, N)")
        remaining = np.unique(np.sort(p, axis=1), axis=0)
        if order is not None:
            key = np.asarray(order(remaining))
            remaining = remaining[np.lexsort((key[:, 1], key[:, 0]))]
        ids = self._entries(remaining)
        rows = self.struct()
        while len(remaining):
            used = np.zeros(self.n, dtype=bool)
            take = np.zeros(len(remaining), dtype=bool)
            for q, (a, b) in enumerate(remaining):
                if not used[a] and not used[b]:
                    used[a] = used[b] = True
                    take[q] = True
            batch = wp.array(remaining[take], dtype=wp.int32, device=self.device)
            bid = wp.array(ids[take], dtype=wp.int32, device=self.device)
            wp.launch(kc.bond_pairs, len(batch), inputs=[batch, bid, rows, status], device=self.device)
            remaining, ids = remaining[~take], ids[~take]
        return True

    def _entries(self, pairs: np.ndarray) -> np.ndarray:
        """Pair ids of the sorted canonical pairs (M, 2); the missing ones get the lowest free
        entries (history zero, state 0: bond_pairs opens them)."""
        a, b = self.pair_a.numpy(), self.pair_b.numpy()
        live = np.flatnonzero(a >= 0)
        keys = a[live].astype(np.int64) * self.n + b[live]
        order = np.argsort(keys, kind="stable")
        want = pairs[:, 0].astype(np.int64) * self.n + pairs[:, 1]
        pos = np.searchsorted(keys[order], want)
        found = pos < len(keys)
        found[found] = keys[order][pos[found]] == want[found]
        ids = np.full(len(want), -1, dtype=np.int32)
        ids[found] = live[order[pos[found]]]
        missing = np.flatnonzero(~found)
        if len(missing):
            free = np.flatnonzero(a < 0)
            if len(free) < len(missing):
                self.grow_pairs(grown_total(self.pair_capacity + len(missing)))
                a, b = self.pair_a.numpy(), self.pair_b.numpy()
                free = np.flatnonzero(a < 0)
            new = free[: len(missing)]
            a[new], b[new] = pairs[missing, 0], pairs[missing, 1]
            self.pair_a.assign(a)
            self.pair_b.assign(b)
            ids[missing] = new
        return ids

    def install_bonds(self, ctx, eps: float, mask: int) -> None:
        """Bond candidate pairs of the masked kinds closer than (1 + eps)(r_i + r_j) (device
        work; the candidate rows of `ctx` must be current)."""
        from ..kernels import contacts as kc

        args = [*ctx.tables(), float(eps), int(mask), ctx.status]
        wp.launch(kc.install_bonds, ctx.n, inputs=args, device=ctx.device)


def kind_mask(kinds) -> int:
    """Bit k set for every kind k in `kinds` (None: all kinds)."""
    if kinds is None:
        return 0xFF
    m = 0
    for k in kinds:
        m |= 1 << int(k)
    return m


def pair_pass(ctx) -> None:
    """Every pair's contact evaluated once, histories updated (device work)."""
    from ..kernels import contacts as kc

    pairs = ctx.contacts.pa.shape[0]
    args = [ctx.particles, ctx.contacts, ctx.L, ctx.periodic, ctx.material, ctx.status]
    wp.launch(kc.pair_forces, pairs, inputs=args, device=ctx.device)


def contact_forces(ctx, serial: bool = False) -> None:
    """f, t <- the contact forces of every particle (device work): the pair pass, then the
    gather (kernels/contacts.py), or with `serial` both as one ordered loop in one thread
    (kernels/serial.py: the CPU's form, the same bits)."""
    from ..kernels import contacts as kc

    if serial:
        from ..kernels import serial as ks

        args = [*ctx.tables(), ctx.material, ctx.status]
        wp.launch(ks.serial_contacts, 1, inputs=args, device=ctx.device)
        return
    pair_pass(ctx)
    wp.launch(
        kc.gather_contacts, ctx.n, inputs=[*ctx.tables(), ctx.status], device=ctx.device, block_dim=ctx.block
    )
