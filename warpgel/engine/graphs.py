"""CUDA-graph cache of a Simulation: captured chunks of k steps, keyed on launch scalars.

A captured graph bakes in every launch argument (scalars and array pointers). The cache is
therefore dropped whenever the Simulation's launch key changes (dt, model scalars, skin,
reach, the integrator and force terms and their launch_key(), the cell list) and whenever
an array is replaced. After a drop the next chunk runs uncaptured ("warm-up": it loads every
kernel module), the one after it is captured and replayed from then on.

Graphs are keyed on the chunk length and on the position buffer the chunk starts from: a
fused step writes its positions into the other buffer, so a chunk of odd length (the
uncaptured rest of a run) leaves the positions in the other buffer, and the next chunk must
replay a graph captured from that buffer (one captured from the first would read positions
as they were before the odd chunk).
"""

from __future__ import annotations

import warnings

import warp as wp


class GraphCache:
    """Graphs by chunk length, the key they were captured under and the warm-up flag;
    `captures` and `uncaptured_steps` count, over the cache's life, the graphs recorded and
    the steps of a graph run that ran as plain launches (warm-up chunks, chunk rests)."""

    def __init__(self):
        self.graphs: dict[tuple, object] = {}
        self.key = None
        self.warm = False
        self.warm_loops: set = set()  # device loops (engine/loops.py) run once uncaptured
        self.captures = 0
        self.uncaptured_steps = 0

    def clear(self) -> None:
        self.graphs.clear()
        self.key = None
        self.warm = False
        self.warm_loops.clear()

    def replay(self, k: int, body, device, start=None) -> bool:
        """Launch the graph of k calls of `body` starting from position buffer `start` (an
        identity, e.g. the array's pointer; captured on first use). False when the driver
        cannot capture or launch graphs (a warning says why); nothing ran then."""
        g = self.graphs.get((k, start))
        if g is None:
            try:
                with wp.ScopedCapture(device=device) as cap:
                    for _ in range(k):
                        body()
            except Exception as e:  # pragma: no cover - depends on driver support
                warnings.warn(f"CUDA graph capture failed ({e}); running without graphs", stacklevel=3)
                return False
            g = cap.graph
            self.graphs[(k, start)] = g
            self.captures += 1
        try:
            wp.capture_launch(g)  # the first launch instantiates the graph
        except RuntimeError as e:  # pragma: no cover - depends on driver support
            warnings.warn(f"CUDA graph launch failed ({e}); running without graphs", stacklevel=3)
            self.clear()
            return False
        return True
