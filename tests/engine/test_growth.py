"""Void growth on the device (Simulation.grow_radii) against the host path (set_radii with the
masses a protocol computes): the same radii, masses and trajectories, to the bit."""

import math

import numpy as np
import pytest

import warpgel as wg
from warpgel.engine import ContactModel, QuickMin, Simulation
from warpgel.errors import InputError

from .helpers import R

RHO_S, RHO_V, KN_S, KN_V = 3690.0, 369.0, 1e3, 1e2


def _system():
    """60 structure particles (kind 0) and 30 voids (kind 1) at r_V0 = 0.2 R, Phi_S = 0.4."""
    rng = np.random.default_rng(4)
    ns, nv = 60, 30
    L = R * (4 * np.pi * ns / (3 * 0.4)) ** (1 / 3)
    kind = np.r_[np.zeros(ns, np.int8), np.ones(nv, np.int8)]
    r = np.where(kind == 0, R, 0.2 * R)
    s = wg.Structure(rng.uniform(0, L, (ns + nv, 3)), r, wg.Box.cube(L), kind=kind)
    model = ContactModel(
        kn={0: KN_S, 1: KN_V}, ks={0: 0.3 * KN_S, 1: 0.3 * KN_V}, density={0: RHO_S, 1: RHO_V}
    )
    sim = Simulation(s, model, device="cpu", contacts=24)
    sim.integrator = QuickMin()
    return sim


def _masses(radii, kind, floor):
    """A protocol's masses: structure at 4/3 pi rho_S R^3, voids max(rho_V 4/3 pi r^3, floor)."""
    m = np.full(radii.shape, RHO_S * 4.0 / 3.0 * math.pi * R**3)
    v = kind == 1
    m[v] = np.maximum(RHO_V * 4.0 / 3.0 * math.pi * radii[v] ** 3, floor)
    return m


def _grow(device_path: bool):
    sim = _system()
    floor = 0.05 * RHO_S * 4.0 / 3.0 * math.pi * R**3  # above the mass of the smallest voids
    sim.set_masses(_masses(sim.radii, sim.kinds, floor))
    sim.dt = 0.2 * sim.critical_dt()
    radii = sim.radii
    for cycle in range(1, 9):
        r_v = 0.2 * R * (cycle + 1)  # up to 1.8 R: voids outgrow the structure particles
        radii[sim.kinds == 1] = r_v
        if device_path:
            sim.grow_radii(1, r_v, density=RHO_V, mass_floor=floor)
        else:
            sim.set_radii(radii, masses=_masses(radii, sim.kinds, floor))
        sim.run(150)
    return sim


def test_device_growth_equals_host_radii_and_masses_bit_for_bit():
    host, dev = _grow(False), _grow(True)
    for name in ("radii", "masses", "positions", "velocities", "spins"):
        np.testing.assert_array_equal(getattr(dev, name), getattr(host, name))
    np.testing.assert_array_equal(
        dev.state.per_particle("inv_inertia"), host.state.per_particle("inv_inertia")
    )
    np.testing.assert_array_equal(dev.bonds(), host.bonds())
    assert dev.radii.max() == pytest.approx(1.8 * R) and dev.strain_energy() > 0


def test_grown_masses_follow_density_scaling_and_the_floor():
    sim = _system()
    sim.set_density_scaling(4.0)
    sim.grow_radii(1, 0.5 * R, density=RHO_V)
    m_void = RHO_V * 4 / 3 * np.pi * (0.5 * R) ** 3 * 4.0  # rho 4/3 pi r^3 times the scaling
    v = sim.kinds == 1
    np.testing.assert_allclose(sim.masses[v], m_void, rtol=1e-14)
    np.testing.assert_allclose(
        1 / sim.state.per_particle("inv_inertia")[v], 0.4 * m_void * (0.5 * R) ** 2, rtol=1e-14
    )
    assert np.all(sim.radii[~v] == R)  # the other kind is untouched
    sim.grow_radii(1, 0.6 * R, density=RHO_V, mass_floor=10 * m_void)
    np.testing.assert_allclose(sim.masses[v], 10 * m_void, rtol=1e-14)
    with pytest.raises(InputError, match="radius"):
        sim.grow_radii(1, -R, density=RHO_V)
    with pytest.raises(InputError, match="critical step"):  # a lighter void than dt allows
        sim.grow_radii(1, 1e-3 * R, density=RHO_V)
