"""CUDA: the relaxation loop replays captured graphs and gives the same result as plain
launches (every kernel is gather-style, the reduction has a fixed order)."""

import numpy as np
import pytest

from warpgel.protocols import VoidExpansion

pytestmark = pytest.mark.cuda

KW = dict(ns=300, n=0.5, r_v0=0.02 * 0.25e-6, q_max=0.6, device="cuda", seed=2)


def run(graph: bool):
    vem = VoidExpansion(**KW)
    make = vem.make_simulation

    def make_sim(structure=None):
        sim = make(structure)
        sim.use_graph = graph
        return sim

    vem.make_simulation = make_sim
    return vem.run()


def test_vem_graph_replay_equals_launches():
    a, b = run(True), run(False)
    for k in ("z", "strain_energy", "relax_steps", "max_overlap"):
        assert np.array_equal(a.series[k], b.series[k]), k
    assert np.array_equal(a.snapshots["00005"]["positions"], b.snapshots["00005"]["positions"])


def test_vem_cuda_matches_cpu_statistically():
    g = run(True)
    c = VoidExpansion(**{**KW, "device": "cpu"}).run()
    # not bitwise (fused multiply-add differs), but the same physics
    assert abs(g.series["z"][-1] - c.series["z"][-1]) < 0.5
