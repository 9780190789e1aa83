"""Mechanics probes under a spatial re-sort (Simulation(resort=k): arrays permuted, ids labels):
a shear test with re-sorting gives the numbers of one without."""

import numpy as np

from warpgel.engine import ContactModel, Simulation
from warpgel.mechanics import build_rheometer, oscillatory_shear
from warpgel.mechanics.engine_access import stiffnesses

from .helpers import bonded_fcc

KN = 100.0
SHEAR = {"cycles": 1, "steps_per_cycle": 400, "samples_per_cycle": 8, "spheres": 1}


def _shear(resort: int):
    rh = build_rheometer(bonded_fcc(3, 3, 5))
    model = rh.model_for(ContactModel(kn=KN, ks=0.0, damping=0.9))
    sim = Simulation(rh.structure, model, device="cpu", resort=resort)
    if resort:
        sim.resort()  # the lattice ids are in layer order: a Morton sort permutes them
        assert sim.state.perm is not None
    return sim, oscillatory_shear(sim, rh, **SHEAR)


def test_shear_with_resort_equals_shear_without():
    plain_sim, plain = _shear(0)
    sorted_sim, resorted = _shear(1)
    # group sums run over particles in storage order: equal to round-off, not to the bit
    for k in ("stress_xz", "strain_xz"):
        np.testing.assert_allclose(resorted.series[k], plain.series[k], rtol=1e-9, atol=1e-12 * KN)
    for k in ("G_prime_plateau", "G_prime_plateau_plate", "G_prime_plateau_sample"):
        np.testing.assert_allclose(resorted.results[k], plain.results[k], rtol=1e-9)
    # the plates were driven by id: every particle ends where it did without re-sorting
    np.testing.assert_allclose(sorted_sim.positions, plain_sim.positions, rtol=0, atol=1e-12 * plain_sim.skin)
    kn, _ = stiffnesses(sorted_sim)
    np.testing.assert_array_equal(kn, stiffnesses(plain_sim)[0])  # id order
