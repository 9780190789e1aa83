"""Deterministic exclusive prefix sums on the device (plain kernels: capturable in CUDA graphs).

A scan of n entries runs in levels of BLOCK: each thread sums one block of BLOCK entries
into the level above (`block_sums`), until a level has at most BLOCK entries, which one
thread scans (`scan_one`); then each level, top down, adds its block's prefix to the
entries below (`block_scan`). Every thread walks BLOCK contiguous entries, so a scan of 1e6
entries is 7 short launches with ~1.6e4 threads at the widest level (a scan with one thread
per 2048-entry block, as before, was latency-bound on the GPU: 1.1 ms at 1e6, measured on an
H100). Integer sums are exact, so the result is the same on any device and in any order.
Used by the cell list (warpgel/grid.py), the candidate rows (warpgel/engine/neighbors.py)
and the pair table (kernels/pairtable.py); `scratch_size(n)` entries of int32 scratch hold
the levels.
"""

import warp as wp

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)

BLOCK_SIZE = 64
BLOCK = wp.constant(BLOCK_SIZE)


@wp.kernel
def block_sums(values: wp.array(dtype=wp.int32), base: int, n: int, sums: wp.array(dtype=wp.int32), up: int):
    """sums[up + b] = values[base + b*BLOCK : base + (b+1)*BLOCK] summed (entries below n)."""
    b = wp.tid()
    s = int(0)
    for k in range(b * BLOCK, wp.min((b + 1) * BLOCK, n)):
        s += values[base + k]
    sums[up + b] = s


@wp.kernel
def scan_one(
    values: wp.array(dtype=wp.int32),
    base: int,
    n: int,
    totals: wp.array(dtype=wp.int32),
    slot: int,
    last: int,
):
    """One thread: values[base : base + n] <- exclusive prefix sums; totals[slot] <- the
    total (with `last` also values[base + n])."""
    s = int(0)
    for k in range(n):
        v = values[base + k]
        values[base + k] = s
        s += v
    totals[slot] = s
    if last != 0:
        values[base + n] = s


@wp.kernel
def block_scan(
    values: wp.array(dtype=wp.int32), base: int, n: int, sums: wp.array(dtype=wp.int32), up: int, last: int
):
    """values[base + k] <- sums[up + b] + the entries of block b before k (b = k / BLOCK);
    with `last`, the final block also writes the total into values[base + n]."""
    b = wp.tid()
    s = sums[up + b]
    for k in range(b * BLOCK, wp.min((b + 1) * BLOCK, n)):
        v = values[base + k]
        values[base + k] = s
        s += v
    if last != 0 and (b + 1) * BLOCK >= n:
        values[base + n] = s


def n_blocks(n: int) -> int:
    """Blocks of BLOCK entries covering n entries (at least 1)."""
    return max(1, -(-int(n) // BLOCK_SIZE))


def levels(n: int) -> list[int]:
    """Entries of each level above n, bottom up, the last one of at most BLOCK entries ([]
    when n itself fits one block)."""
    out = []
    while n > BLOCK_SIZE:
        n = n_blocks(n)
        out.append(n)
    return out


def scratch_size(n: int) -> int:
    """int32 scratch entries exclusive_scan needs for n entries (at least 1)."""
    return max(1, sum(levels(n)))


def exclusive_scan(values, n: int, scratch, totals, slot: int, device) -> None:
    """values[:n] <- exclusive prefix sums, values[n] and totals[slot] <- the total (values has
    n + 1 entries; scratch has scratch_size(n))."""
    sizes = [int(n), *levels(n)]
    arrays = [values] + [scratch] * (len(sizes) - 1)  # level 0 is values, the others scratch
    bases = [0] + [sum(sizes[1:k]) for k in range(1, len(sizes))]
    top = len(sizes) - 1
    for k in range(top):  # up: block sums into the level above
        inputs = [arrays[k], bases[k], sizes[k], scratch, bases[k + 1]]
        wp.launch(block_sums, sizes[k + 1], inputs=inputs, device=device)
    inputs = [arrays[top], bases[top], sizes[top], totals, slot, int(top == 0)]
    wp.launch(scan_one, 1, inputs=inputs, device=device)
    for k in range(top - 1, -1, -1):  # down: each block adds its prefix
        inputs = [arrays[k], bases[k], sizes[k], scratch, bases[k + 1], int(k == 0)]
        wp.launch(block_scan, sizes[k + 1], inputs=inputs, device=device)
