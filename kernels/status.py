"""Named slots of the engine's status array (int32[SIZE]), shared by kernels and host.

Kernels write status only with integer atomics (atomic_add / atomic_max), so the values do
not depend on thread order. The host reads the whole array once per chunk of steps
(warpgel.engine.status): overflow and divergence slots raise, the counters are reported, and
the fill levels (MAX_SLOTS, CANDIDATE_ENTRIES, MAX_PAIRS) let the tables grow before they overflow.

Slot 0 is unused and stays zero (checkpoints written with 8 to 13 slots load unchanged: the
missing slots are zero-padded).
"""

import warp as wp

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)

CANDIDATE_OVERFLOW = wp.constant(1)  # candidate entries a rebuild needed beyond the flat array (0: none)
SLOT_OVERFLOW = wp.constant(2)  # i + 1 of a particle whose slot row was full (0: none)
NON_FINITE = wp.constant(3)  # i + 1 of a particle with a non-finite state (0: none)
LEFT_BOX = wp.constant(4)  # i + 1 of a particle outside a closed axis (0: none)
BROKEN_TENSILE = wp.constant(5)  # bonds broken in tension so far
BROKEN_SHEAR = wp.constant(6)  # bonds broken in shear so far
REBUILDS = wp.constant(7)  # candidate-row rebuilds so far
CELL_OCCUPANCY = wp.constant(8)  # highest occupancy of one cell of the current cell list
MAX_SLOTS = wp.constant(9)  # highest number of occupied slots in any slot row
MAX_CANDIDATES = wp.constant(10)  # highest candidate count of any row at a rebuild
PAIR_OVERFLOW = wp.constant(11)  # new pairs that found no free pair-table entry (0: none)
MAX_PAIRS = wp.constant(12)  # highest number of pair-table entries in use after a rebuild
CANDIDATE_ENTRIES = wp.constant(13)  # highest number of candidate entries (all rows) at a rebuild
SIZE = 14

NAMES = {
    "CANDIDATE_OVERFLOW": CANDIDATE_OVERFLOW,
    "SLOT_OVERFLOW": SLOT_OVERFLOW,
    "NON_FINITE": NON_FINITE,
    "LEFT_BOX": LEFT_BOX,
    "BROKEN_TENSILE": BROKEN_TENSILE,
    "BROKEN_SHEAR": BROKEN_SHEAR,
    "REBUILDS": REBUILDS,
    "CELL_OCCUPANCY": CELL_OCCUPANCY,
    "MAX_SLOTS": MAX_SLOTS,
    "MAX_CANDIDATES": MAX_CANDIDATES,
    "PAIR_OVERFLOW": PAIR_OVERFLOW,
    "MAX_PAIRS": MAX_PAIRS,
    "CANDIDATE_ENTRIES": CANDIDATE_ENTRIES,
}


@wp.func
def raise_max(status: wp.array(dtype=wp.int32), slot: int, value: int):
    """status[slot] = max(status[slot], value), with an atomic only when it would grow
    (a fill level is read by every thread but rarely changes)."""
    if value > status[slot]:
        wp.atomic_max(status, slot, value)
