"""The guard of a device loop (warpgel/engine/loops.py): after each chunk of steps it counts
the chunk and clears the loop's flag when the chunk budget is spent or when the status array
needs the host: an error slot set, or a table past the fill level at which the host check
(warpgel/engine/status.py) grows it. The comparisons are those of the host check, on the same
numbers (thresholds computed on the host, exact in float64), so a device loop returns to the
host exactly at the chunk where a host-stepped run would act."""

import warp as wp

from .status import (
    CANDIDATE_ENTRIES,
    CANDIDATE_OVERFLOW,
    LEFT_BOX,
    MAX_PAIRS,
    MAX_SLOTS,
    NON_FINITE,
    PAIR_OVERFLOW,
    SLOT_OVERFLOW,
)

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)

GO = wp.constant(0)  # loop[GO]: 1 while the loop runs (the while node's condition)
CHUNKS = wp.constant(1)  # loop[CHUNKS]: chunks run
LIMIT = wp.constant(2)  # loop[LIMIT]: chunk budget


@wp.kernel
def loop_guard(
    status: wp.array(dtype=wp.int32),
    slots_at: wp.float64,
    pairs_at: wp.float64,
    entries_at: wp.float64,
    loop: wp.array(dtype=wp.int32),
):
    loop[CHUNKS] = loop[CHUNKS] + 1
    host = status[CANDIDATE_OVERFLOW] > 0 or status[PAIR_OVERFLOW] > 0 or status[SLOT_OVERFLOW] > 0
    host = host or status[NON_FINITE] > 0 or status[LEFT_BOX] > 0
    host = host or wp.float64(status[MAX_SLOTS]) > slots_at or wp.float64(status[MAX_PAIRS]) > pairs_at
    host = host or wp.float64(status[CANDIDATE_ENTRIES]) > entries_at
    if host or loop[CHUNKS] >= loop[LIMIT]:
        loop[GO] = 0
