"""Threads per block of the per-particle step kernels on CUDA.

Warp launches 256 threads per block unless told otherwise. At the thesis' sizes that leaves
most of a GPU idle: N = 8 000 particles make 32 blocks for the 132 multiprocessors of an
H100, so the per-particle kernels of a step (the contact and DLVO gathers, the integrators:
each thread walks its rows in a chain of dependent loads and float64 arithmetic) run on a
quarter of the card. `particle_block` takes the largest power of two from 32 to 256 that
still gives every multiprocessor a block. Threads never sum across each other, so the block
size changes no result, only the speed.

WARPGEL_BLOCK_DIM=<32..1024, a multiple of 32> fixes the value on CUDA (256 = Warp's
default), for before/after measurements in one process tree.

Measured on the H100 (docs/benchmarks.md, fourth session): +2 % for the DEM step and BD at
N = 8 000, -2 % for VEM at 12 000, nothing at 1e6: the step kernels at these sizes are
chains of dependent loads whatever the block.
"""

from __future__ import annotations

import warp as wp

from ..errors import InputError

ENV = "WARPGEL_BLOCK_DIM"


def particle_block(device, n: int) -> int | None:
    """Threads per block for a launch of n threads on `device`; None (Warp's default) on
    the CPU, which runs one thread per block whatever is asked."""
    d = wp.get_device(device)
    if not d.is_cuda:
        return None
    return fixed_block() or block_for(n, int(d.sm_count))


def block_for(n: int, sm_count: int) -> int:
    """The largest power of two in [32, 256] with n / block >= sm_count (32 below)."""
    b = 256
    while b > 32 and n < b * max(sm_count, 1):
        b //= 2
    return b


def fixed_block() -> int | None:
    """The block size set by WARPGEL_BLOCK_DIM (None when unset); InputError when invalid."""
    from ..kernels.env import multiple

    return multiple(ENV, 32, 32, 1024, error=InputError)
