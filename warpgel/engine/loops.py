"""Device loops: chunks of steps repeated on the device until a device-side test says stop.

`run_until(sim, chunk, max_chunks, decide, key)` runs up to `max_chunks` chunks of `chunk`
steps (at most MAX_CHUNKS: the host gets control back every few seconds at worst). After
each chunk, `decide(ctx, loop)` enqueues kernels that clear loop[GO] to stop (e.g. a
relaxation's stop rule on its on-device reduction, protocols/relax.py), then the
guard (kernels/loop.py) counts the chunk and stops the loop where the host check would act
(an error, a table to grow) or when the budget is spent. On CUDA with graphs the whole loop
is one captured graph with a while node (wp.capture_while), cached with the chunk graphs
under `key`: a relaxation of thousands of steps is one graph launch and one read instead of
a launch, a status read and an observation read per chunk. Without graphs (the CPU, a
warm-up) the same kernels run and wp.capture_while reads the flag on the host.

After the loop the host does what sim.run does after a chunk: step count, time, the status
check (which raises or grows a table), so a run stepped this way is bit-identical to one
stepped by sim.run(chunk) calls with the same test between them (tests/engine/test_loops.py).
With `Simulation.device_loops` on, sim.run itself repeats its full chunks this way (no test:
the loop ends at the step count, an error or a table to grow).
The status check runs per loop instead of per chunk: a table grows at the loop's end, where
the guard stopped it, not earlier.
"""

from __future__ import annotations

import warnings

import numpy as np
import warp as wp

from .status import GROW_AT, TOTAL_GROW_AT

RUN_CHUNK = 64  # sim.run's default chunk, whose clock sums a device loop repeats
# chunks per loop at most: the host gets control back (Ctrl-C, progress, a wall limit) every
# 4 096 steps of 64 (~0.2 s at N = 8 000, ~4 s at 1e6 on an H100), at one read per loop
MAX_CHUNKS = 64


def loop_ok(sim, chunk: int) -> bool:
    """Whether `chunk` steps can repeat as a device loop: no in-run re-sort (host work), and
    where the step may fuse, an even chunk (a fused step swaps the position buffers, and a
    captured chunk must end in the buffer it started from, as sim.run's chunks of 64 do)."""
    return not sim.resort_every and (chunk % 2 == 0 or not sim._fuse)


def run_until(sim, chunk: int, max_chunks: int, decide=None, key=(), clock: int = RUN_CHUNK) -> int:
    """Run up to max_chunks chunks of `chunk` steps while decide(ctx, loop) (None: no test)
    leaves loop[GO] set (module docstring). The clock advances as sim.run(chunk) with chunks
    of `clock` steps would advance it. Returns the number of chunks run (>= 1)."""
    from ..kernels import loop as kl

    chunk, max_chunks = int(chunk), int(max_chunks)
    if chunk < 1 or max_chunks < 1 or not loop_ok(sim, chunk):
        raise ValueError(f"no device loop of {max_chunks} chunks of {chunk} steps here")
    max_chunks = min(max_chunks, MAX_CHUNKS)
    cuda_graph, _ = sim._prepare(chunk)
    graphs = sim._graphs
    x_before = sim.state.x
    thresholds = (
        GROW_AT * sim.n_slots,
        TOTAL_GROW_AT * sim.table.pair_capacity,
        TOTAL_GROW_AT * sim.neighbors.entries,
    )
    gkey = ("loop", chunk, thresholds, key, x_before.ptr)
    if cuda_graph and gkey not in graphs.warm_loops:
        max_chunks = 1  # a warm-up chunk, uncaptured (it loads every kernel module); the next call captures
    if sim._loop is None:
        sim._loop = wp.zeros(3, dtype=wp.int32, device=sim.device)
    loop = sim._loop
    loop.assign(np.array([1, 0, max_chunks], dtype=np.int32))

    def body():
        for _ in range(chunk):
            sim._body()
        if decide is not None:
            decide(sim.ctx, loop)
        wp.launch(kl.loop_guard, 1, inputs=[sim.status.array, *thresholds], outputs=[loop], device=sim.device)

    g = None
    if cuda_graph and gkey in graphs.warm_loops:
        g = graphs.graphs.get(gkey)
        if g is None:
            try:
                with wp.ScopedCapture(device=sim.device) as cap:
                    wp.capture_while(loop, body)
            except Exception as e:  # pragma: no cover - depends on driver support (CUDA 12.4+)
                warnings.warn(f"device loop capture failed ({e}); stepping from the host", stacklevel=3)
                if sim.state.x is not x_before:  # a capture that failed half-way
                    sim.state.swap_positions()
                sim.device_loops = False
                cuda_graph = False
            else:
                g = graphs.graphs[gkey] = cap.graph
                graphs.captures += 1
    if g is not None:
        try:
            wp.capture_launch(g)  # the first launch instantiates the graph
        except RuntimeError as e:  # pragma: no cover - depends on driver support
            warnings.warn(f"device loop launch failed ({e}); stepping from the host", stacklevel=3)
            graphs.graphs.pop(gkey, None)
            sim.device_loops = False
            g = None
    if g is not None:
        chunks = int(loop.numpy()[kl.CHUNKS])
    else:
        wp.capture_while(loop, body)  # uncaptured: the flag is read on the host per chunk
        chunks = int(loop.numpy()[kl.CHUNKS])
        graphs.warm = True
        if cuda_graph:
            graphs.warm_loops.add(gkey)
            graphs.uncaptured_steps += chunks * chunk
    for _ in range(chunks):  # the clock as sim.run(chunk) calls advance it (same float sums)
        done = 0
        while done < chunk:
            k = min(clock, chunk - done)
            sim.step_count += k
            sim.time += k * sim._dt
            done += k
    sim._check_status()
    return chunks
