"""Energy conservation without friction or damping; momentum with friction on."""

import numpy as np

import warpgel as wg
from warpgel.engine import ContactModel, Simulation

from .helpers import R, lattice_gas, mass


def _total_energy_at_step(sim):
    """Energy at integer step n from half-step velocities around it."""
    x_n_strain = sim.strain_energy()
    v_before, w_before = sim.velocities, sim.spins
    sim.step()
    v = 0.5 * (v_before + sim.velocities)
    w = 0.5 * (w_before + sim.spins)
    m = sim.masses[:, None]
    inertia = 0.4 * m * sim.radii[:, None] ** 2
    ke = 0.5 * np.sum(m * v * v) + 0.5 * np.sum(inertia * w * w)
    return ke + x_n_strain


def test_energy_conservation_1000_particles(device):
    s, v = lattice_gas(n_side=10, spacing=2.3, speed=3.0)
    sim = Simulation(s, ContactModel(kn=1e3, ks=0.0, friction=0.0, damping=0.0), device=device, safety=0.05)
    sim.velocities = v
    e0 = _total_energy_at_step(sim)
    sim.run(10_000 - 2)
    e1 = _total_energy_at_step(sim)
    n_contacts = len(sim.contacts()["i"])
    assert sim.diagnostics.rebuilds > 1  # particles moved through the neighbour skin
    print("energy drift", (e1 - e0) / e0, "contacts", n_contacts, "rebuilds", sim.diagnostics.rebuilds)
    assert abs(e1 - e0) / e0 < 1e-4, (e0, e1, n_contacts)


def test_momentum_conserved_with_friction(device, rng):
    # a cluster flying in a closed (non-periodic) box: no images, so angular momentum is defined
    n = 64
    g = np.arange(4) * 1.98 * R
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3) + 100 * R
    s = wg.Structure(x + rng.normal(scale=0.005 * R, size=x.shape), R, wg.Box.cube(200 * R, periodic=False))
    sim = Simulation(s, ContactModel(kn=1e3, ks=3e2, friction=0.5, damping=0.0), device=device)
    sim.velocities = rng.normal(scale=1e-3, size=(n, 3))
    sim.spins = rng.normal(scale=1e3, size=(n, 3))

    def momenta():
        m = sim.masses[:, None]
        inertia = 0.4 * m * sim.radii[:, None] ** 2
        x, v, w = sim.positions, sim.velocities, sim.spins
        return (m * v).sum(0), (m * np.cross(x, v) + inertia * w).sum(0)

    p0, l0 = momenta()
    sim.run(10)
    c = sim.contacts()
    assert len(c["i"]) > 20
    assert np.any(np.linalg.norm(c["shear_force"], axis=1) > 0)
    sim.run(1990)
    p1, l1 = momenta()
    p_scale = np.sum(np.abs(mass() * sim.velocities))
    l_scale = np.sum(np.abs(mass() * np.cross(sim.positions, sim.velocities)))
    assert np.all(np.abs(p1 - p0) < 1e-12 * p_scale)
    assert np.all(np.abs(l1 - l0) < 1e-11 * l_scale)
