"""Deterministic exclusive prefix sums on the device (plain kernels: capturable in CUDA graphs).

Three launches per scan: each thread sums one block of BLOCK entries, one thread scans the
block sums, then each thread writes the prefix of its block. Integer arithmetic in a fixed
order: the same result on any device. Used by the neighbour rebuild (kernels/pairtable.py)
to place new pair-table entries without sorting.
"""

import warp as wp

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)

BLOCK_SIZE = 2048
BLOCK = wp.constant(BLOCK_SIZE)


@wp.kernel
def block_sums(values: wp.array(dtype=wp.int32), n: int, sums: wp.array(dtype=wp.int32)):
    """sums[b] = values[b*BLOCK : (b+1)*BLOCK] summed (entries below n)."""
    b = wp.tid()
    s = int(0)
    for k in range(b * BLOCK, wp.min((b + 1) * BLOCK, n)):
        s += values[k]
    sums[b] = s


@wp.kernel
def scan_sums(sums: wp.array(dtype=wp.int32), totals: wp.array(dtype=wp.int32), slot: int):
    """Exclusive scan of the block sums in place (one thread); totals[slot] = the grand total."""
    s = int(0)
    for b in range(sums.shape[0]):
        v = sums[b]
        sums[b] = s
        s += v
    totals[slot] = s


@wp.kernel
def block_scan(values: wp.array(dtype=wp.int32), n: int, sums: wp.array(dtype=wp.int32)):
    """values[k] <- sum of values[:k] (in place; values has n + 1 entries, the last one
    receives the total)."""
    b = wp.tid()
    s = sums[b]
    for k in range(b * BLOCK, wp.min((b + 1) * BLOCK, n)):
        v = values[k]
        values[k] = s
        s += v
    if (b + 1) * BLOCK >= n:
        values[n] = s


def n_blocks(n: int) -> int:
    return max(1, -(-int(n) // BLOCK_SIZE))


def exclusive_scan(values, n: int, sums, totals, slot: int, device) -> None:
    """values[:n] <- exclusive prefix sums, values[n] and totals[slot] <- the total."""
    wp.launch(block_sums, sums.shape[0], inputs=[values, n, sums], device=device)
    wp.launch(scan_sums, 1, inputs=[sums, totals, slot], device=device)
    wp.launch(block_scan, sums.shape[0], inputs=[values, n, sums], device=device)
