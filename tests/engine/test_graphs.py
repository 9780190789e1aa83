"""CUDA-graph cache: a graph is replayed only from the position buffer it was captured from.

A fused step writes the new positions into the second buffer, so a chunk of odd length
(the uncaptured rest of a run) leaves the positions in the other buffer. A graph captured
from the first buffer, replayed then, would read the positions as they were before that
chunk: found on an H100 (2026-12-15), where the shear of a lattice with 625 steps per sample
(9 x 64 + 49) gave G'p 0.27 % off the CPU and a VEM run differed with and without graphs.
"""

import numpy as np
import pytest
import warp as wp

from warpgel.engine.graphs import GraphCache


class FakeCapture:
    """Stands in for wp.ScopedCapture on the CPU: runs nothing, records one capture."""

    captures = []

    def __init__(self, device=None):
        self.graph = object()

    def __enter__(self):
        FakeCapture.captures.append(self.graph)
        return self

    def __exit__(self, *exc):
        return False


def test_graphs_are_keyed_on_the_start_buffer(monkeypatch):
    launched = []
    monkeypatch.setattr(wp, "ScopedCapture", FakeCapture)
    monkeypatch.setattr(wp, "capture_launch", launched.append)
    FakeCapture.captures = []
    cache, calls = GraphCache(), []
    body = lambda: calls.append(1)  # noqa: E731
    assert cache.replay(64, body, "cuda:0", start="A")
    assert cache.replay(64, body, "cuda:0", start="B")  # the other buffer: a second capture
    assert cache.replay(64, body, "cuda:0", start="A")  # replays the first graph
    assert cache.replay(32, body, "cuda:0", start="A")  # another length: a third capture
    assert len(FakeCapture.captures) == 3 and len(calls) == 3 * 64 - 32
    assert launched == [FakeCapture.captures[i] for i in (0, 1, 0, 2)]
    assert cache.captures == 3
    cache.clear()
    assert cache.replay(64, body, "cuda:0", start="A") and len(FakeCapture.captures) == 4
    assert cache.captures == 4  # counted over the cache's life, not reset by clear()


@pytest.mark.cuda
def test_graph_counts_count_captures_and_warm_up_steps():
    """A run of 3 chunks and a rest of 10 steps: the first chunk runs uncaptured (warm-up),
    the second is captured and replayed, the rest runs uncaptured (a table growth in the run
    would add warm-up chunks and captures, never a partial chunk)."""
    import warpgel as wg
    from warpgel.engine import ContactModel, Simulation

    from .helpers import R

    rng = np.random.default_rng(4)
    L = R * (4 * np.pi * 500 / (3 * 0.3)) ** (1 / 3)
    sim = Simulation(
        wg.Structure(rng.uniform(0, L, (500, 3)), R, wg.Box.cube(L)), ContactModel(), device="cuda"
    )
    sim.run(3 * 64 + 10)
    c = sim.graph_counts
    assert c["graph_captures"] >= 1 and c["uncaptured_steps"] >= 74 and c["uncaptured_steps"] % 64 == 10
    assert c["rebuilds"] >= 1


def test_graph_counts_are_zero_without_graphs():
    import warpgel as wg
    from warpgel.engine import ContactModel, Simulation

    from .helpers import R

    rng = np.random.default_rng(4)
    L = R * (4 * np.pi * 200 / (3 * 0.3)) ** (1 / 3)
    sim = Simulation(
        wg.Structure(rng.uniform(0, L, (200, 3)), R, wg.Box.cube(L)), ContactModel(), device="cpu"
    )
    sim.run(130)
    c = sim.graph_counts
    assert (c["graph_captures"], c["uncaptured_steps"]) == (0, 0) and c[
        "rebuilds"
    ] == sim.diagnostics.rebuilds >= 1


@pytest.mark.cuda
def test_fused_graph_replay_after_an_odd_rest_equals_launches():
    """Runs of 625 steps (9 chunks of 64 and an odd rest of 49), fused, with and without
    graphs: bit-identical on the same device."""
    import warpgel as wg
    from warpgel.engine import ContactModel, Simulation

    from .helpers import R

    rng = np.random.default_rng(3)
    n, phi = 1000, 0.45
    L = R * (4 * np.pi * n / (3 * phi)) ** (1 / 3)
    s = wg.Structure(rng.uniform(0, L, (n, 3)), R, wg.Box.cube(L))
    model = ContactModel(kn=100.0, ks=10.0, friction=0.3, damping=0.7)
    sims = []
    for graph in (True, False):
        sim = Simulation(s, model, device="cuda")
        sim.fuse, sim.use_graph = True, graph
        for _ in range(4):
            sim.run(625)
        sims.append(sim)
    for name in ("positions", "velocities", "spins"):
        np.testing.assert_array_equal(getattr(sims[0], name), getattr(sims[1], name), err_msg=name)
