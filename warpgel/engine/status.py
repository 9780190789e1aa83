"""Host side of the status array (kernels/status.py): read once per chunk -> errors, growth.

`check(sim)` is the per-chunk check of Simulation.run (and of host calls that launch
kernels): one device->host copy of the status array, then in this order

1. CANDIDATE_OVERFLOW, PAIR_OVERFLOW, SLOT_OVERFLOW raise CapacityError; NON_FINITE, LEFT_BOX raise
   DivergenceError (the messages say what to do);
2. table growth: when the fullest contact row (MAX_SLOTS) passes 75 % of its width, the
   slot rows grow to 1.5 x the fullest row + 8 (a rebuild requested); the two tables that
   hold a total over all particles, the pair table (MAX_PAIRS) and the flat array of
   candidate entries (CANDIDATE_ENTRIES), grow when they pass 85 %: the first time to 1.2 x
   their entries in use + 64, after that to 1.5 x (`regrown_total`: a system that keeps
   gaining contacts, as void expansion does, then regrows every ~30 % rather than every
   ~2 %; each growth replaces arrays and so drops the captured CUDA graphs), and the
   candidate entries to two per pair-table entry at least (NeighborList.room) (history and
   rows kept, graphs dropped; growth changes no result);
3. counters (rebuilds, broken bonds) into sim.diagnostics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from ..errors import CapacityError, DivergenceError

GROW_AT = 0.75  # fill fraction of the fullest slot row that triggers growth


TOTAL_GROW_AT = 0.85  # fill fraction of the pair table / candidate entries that triggers growth


def grown(fullest: int) -> int:
    """New table width for a fullest row of `fullest` entries (fill below 2/3 after)."""
    return int(math.ceil(1.5 * fullest)) + 8


def grown_total(used: int) -> int:
    """Size of the pair table or of the candidate entries for `used` entries when they are
    sized at a host rebuild or after an overflow (fill ~83 % after). Tighter than the slot
    rows: these hold a total over all N particles, which changes by a small fraction between
    two checks, while one row can fill up at once."""
    return int(math.ceil(1.2 * used)) + 64


def regrown_total(used: int, earlier: int) -> int:
    """Size of the pair table or of the candidate entries that passed TOTAL_GROW_AT during a
    run, having grown so `earlier` times before: the first time as grown_total (a packing
    that settled a little past the trigger keeps its memory), after that 1.5 x + 64 (fill
    2/3 after: a system that keeps gaining contacts, as void expansion does, would
    otherwise regrow every ~2 %, each time dropping the captured CUDA graphs)."""
    return grown_total(used) if earlier == 0 else int(math.ceil(1.5 * used)) + 64


@dataclass
class Diagnostics:
    """Counters of what the run did (reported, never silent)."""

    rebuilds: int = 0
    broken_tensile: int = 0
    broken_shear: int = 0
    extra: dict = field(default_factory=dict)


class Status:
    """The device status array int32[SIZE] and its host reads."""

    def __init__(self, device: str):
        from ..kernels import status as ks

        self.array = wp.zeros(ks.SIZE, dtype=wp.int32, device=device)

    def read(self) -> np.ndarray:
        """All slots (one device->host copy)."""
        return self.array.numpy()

    def named(self) -> dict:
        """{slot name: value} (kernels.status.NAMES)."""
        from ..kernels import status as ks

        s = self.read()
        return {name: int(s[slot]) for name, slot in ks.NAMES.items()}

    def load(self, values) -> None:
        """Restore a checkpoint's status (shorter arrays of older versions are zero-padded)."""
        from ..errors import InputError
        from ..kernels import status as ks

        a = np.asarray(values, dtype=np.int32).ravel()
        if a.size > ks.SIZE:
            raise InputError(f"checkpoint array status has shape {a.shape}, expected ({ks.SIZE},)")
        v = np.zeros(ks.SIZE, dtype=np.int32)
        v[: a.size] = a
        self.array.assign(v)


def _id(sim, flag: int) -> int:
    """The particle id of a status flag i + 1 (i a storage index)."""
    k = int(flag) - 1
    return k if sim.state.perm is None else int(sim.state.perm[k])


def _check_errors(sim, s) -> None:
    from ..kernels import status as ks

    if s[ks.CANDIDATE_OVERFLOW] > 0:
        raise CapacityError(
            f"neighbour capacity exceeded: a rebuild during a run found {int(s[ks.CANDIDATE_OVERFLOW])} "
            f"candidate entries, room for {sim.neighbors.entries} (they grow at the per-chunk check "
            "and before a run; use a shorter chunk or a larger capacity= if the packing changes "
            "this fast)"
        )
    if s[ks.PAIR_OVERFLOW] > 0:
        raise CapacityError(
            f"pair table overflow: {int(s[ks.PAIR_OVERFLOW])} new neighbour pairs found no entry "
            f"({sim.table.pair_capacity} entries) during a run (the table grows at the per-chunk "
            "check and before a run; use a shorter chunk if the packing changes this fast)"
        )
    if s[ks.SLOT_OVERFLOW] > 0:
        raise CapacityError(
            f"contact slots exceeded at particle {_id(sim, s[ks.SLOT_OVERFLOW])}: more than "
            f"{sim.n_slots} contacts; create the Simulation with a larger contacts="
        )
    if s[ks.NON_FINITE] > 0:
        raise DivergenceError(
            f"non-finite position or velocity at particle {_id(sim, s[ks.NON_FINITE])} near step "
            f"{sim.step_count}: the run diverged (time step too large or overlaps too deep?)"
        )
    if s[ks.LEFT_BOX] > 0:
        raise DivergenceError(
            f"particle {_id(sim, s[ks.LEFT_BOX])} left the non-periodic box near step {sim.step_count}"
        )


def check(sim) -> None:
    """The per-chunk check (module docstring)."""
    from ..kernels import status as ks

    s = sim.status.read()
    _check_errors(sim, s)
    if s[ks.MAX_SLOTS] > GROW_AT * sim.n_slots:
        sim.grow_tables(contacts=grown(int(s[ks.MAX_SLOTS])))
    if s[ks.MAX_PAIRS] > TOTAL_GROW_AT * sim.table.pair_capacity:
        sim.table.grow_pairs(regrown_total(int(s[ks.MAX_PAIRS]), sim.table.regrowths))
        sim.table.regrowths += 1
    nl = sim.neighbors
    nl.grow(nl.room(sim.table.pair_capacity))  # candidate entries follow the pair table
    if s[ks.CANDIDATE_ENTRIES] > TOTAL_GROW_AT * nl.entries:
        nl.grow(regrown_total(int(s[ks.CANDIDATE_ENTRIES]), nl.regrowths))
        nl.regrowths += 1
    d = sim.diagnostics
    d.broken_tensile = int(s[ks.BROKEN_TENSILE])
    d.broken_shear = int(s[ks.BROKEN_SHEAR])
    d.rebuilds = int(s[ks.REBUILDS])
