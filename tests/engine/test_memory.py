"""Engine memory: arrays stored only when used (f_ext), the compact cell list."""

import numpy as np

from warpgel.engine import ContactModel, Simulation

from .helpers import lattice_gas, mass


def _gas(**kw):
    s, v = lattice_gas(n_side=4, spacing=3.0)  # no contacts: free flight
    sim = Simulation(s, ContactModel(damping=0.0), device="cpu", **kw)
    sim.velocities = v
    return sim, v


def test_an_external_force_set_after_a_run_accelerates_free_particles():
    """f_ext is one zero until set; once set, a free particle gains v = F t / m (leapfrog with
    no damping is exact for a constant force)."""
    sim, v0 = _gas()
    sim.run(3)
    assert sim.state.f_ext.shape[0] == 1  # nothing stored for the unset external force
    np.testing.assert_array_equal(sim.velocities, v0)  # no force, no change
    F = np.array([2e-12, -1e-12, 0.5e-12])  # N
    sim.set_external_force(F)
    assert sim.state.f_ext.shape[0] == sim.n
    sim.run(5)
    expect = v0 + F * (5 * sim.dt) / mass()  # dv = F dt / m per step
    np.testing.assert_allclose(sim.velocities, expect, rtol=1e-12, atol=1e-18)


def test_a_checkpoint_without_external_forces_keeps_the_layout_and_resumes():
    sim, _ = _gas()
    sim.run(4)
    d = sim.state_dict()
    assert d["f_ext"].shape == (sim.n, 3) and not d["f_ext"].any()  # HDF5 layout unchanged
    twin, _ = _gas()
    twin.load_state(d)
    assert twin.state.f_ext.shape[0] == 1
    sim.run(6)
    twin.run(6)
    np.testing.assert_array_equal(twin.positions, sim.positions)


def test_external_force_survives_a_resort_and_a_checkpoint():
    """A force set on particle 0 (id) stays with particle 0 through a re-sort and a restart."""
    sim, _ = _gas()
    F = np.zeros((sim.n, 3))
    F[0] = (1e-12, 0.0, 0.0)
    sim.set_external_force(F)
    sim.resort()
    d = sim.state_dict()
    np.testing.assert_array_equal(d["f_ext"], F)
    twin, _ = _gas()
    twin.load_state(d)
    np.testing.assert_array_equal(twin.state.public(twin.state.external_forces()), F)


def test_the_cell_list_is_compact():
    """Cell ends and one id per particle: 4 (2 cells + N) bytes, whatever the crowding."""
    sim, _ = _gas()
    g = sim.neighbors.grid
    assert g.cell_items.shape == (sim.n + 1,)  # + 1: the pair-table update's scratch
    assert g.nbytes <= 4 * (2 * g.n_cells + sim.n) + 16
