"""benchmarks/dem_step.py --profiler-window: one bonded step's kernels between the driver's
cuProfilerStart / cuProfilerStop, for Nsight Compute; the step moves nothing."""

import ctypes

import numpy as np

from warpgel.engine import ContactModel, Simulation

from .helpers import benchmark, random_packing


class _Driver:
    def __init__(self):
        self.calls = []

    def __getattr__(self, name):
        return lambda: self.calls.append(name)


def test_the_window_brackets_one_step_that_moves_nothing(monkeypatch):
    bench = benchmark("dem_step")
    driver = _Driver()
    monkeypatch.setattr(ctypes, "CDLL", lambda name: driver if name == "libcuda.so.1" else None)
    sim = Simulation(random_packing(n=400, phi=0.5), ContactModel(kn=100.0, ks=10.0), device="cpu")
    sim.install_bonds(eps=0.01)
    sim.velocities = np.random.default_rng(0).standard_normal((sim.n, 3)) * 1e-3
    sim.run(4)
    x, v = sim.positions.copy(), sim.velocities.copy()
    bench.profiler_window(sim, "cpu")
    assert driver.calls == ["cuProfilerStart", "cuProfilerStop"]
    assert np.array_equal(sim.positions, x)
    assert np.array_equal(sim.velocities, v)
