"""Engine memory: arrays stored only when used (f_ext), stiffnesses by kind, the compact cell
list."""

import numpy as np
import pytest
import warp as wp

from warpgel.engine import ContactModel, Simulation

from .helpers import benchmark, lattice_gas, mass, random_packing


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


def _two_kind_sim(kn, ks):
    s = random_packing(n=120, phi=0.45, seed=3)  # overlapping: contacts from the first step
    s.kind = (np.arange(s.n) % 2).astype(np.int8)
    model = ContactModel(kn=kn, ks=ks, friction=0.3, damping=0.5)
    return Simulation(s, model, device="cpu", dt=1e-9)


def test_stiffnesses_by_kind_are_a_table_and_give_the_same_bits():
    """kn, ks (and inverse masses) that depend on the kind alone are stored by kind (2
    entries, not N), whether given as a dict or as (N,) arrays; a kn that differs within a
    kind stays (N,). The kernels read both forms to the same bits: a run with the tables
    equals one with (N,) arrays."""
    by_kind = _two_kind_sim({0: 100.0, 1: 40.0}, {0: 10.0, 1: 4.0})
    assert by_kind.state.kn.shape == (2,) and by_kind.state.ks.shape == (2,)
    assert by_kind.state.inv_mass.shape == (2,)  # one radius and density per kind: masses too
    kn = np.where(np.arange(120) % 2 == 0, 100.0, 40.0)
    ks = np.where(np.arange(120) % 2 == 0, 10.0, 4.0)
    per_particle = _two_kind_sim(kn, ks)
    assert per_particle.state.kn.shape == (2,)  # same values: also stored by kind
    im, ii = per_particle.state.per_particle("inv_mass"), per_particle.state.per_particle("inv_inertia")
    for name, v in (("kn", kn), ("ks", ks), ("inv_mass", im), ("inv_inertia", ii)):  # (N,) form
        setattr(per_particle.state, name, wp.array(v, dtype=wp.float64, device="cpu"))
    per_particle._invalidate()
    kn_mixed = kn.copy()
    kn_mixed[1] = 41.0  # kind 1 no longer has one value: (N,) storage
    mixed = _two_kind_sim(kn_mixed, ks)
    assert mixed.state.kn.shape == (120,) and mixed.state.ks.shape == (2,)
    np.testing.assert_array_equal(mixed.state.per_particle("kn"), kn_mixed)
    for sim in (by_kind, per_particle):
        sim.run(40)
        np.testing.assert_array_equal(sim.state.per_particle("kn"), kn)
    assert len(by_kind.contacts()["i"]) > 0
    np.testing.assert_array_equal(by_kind.positions, per_particle.positions)
    np.testing.assert_array_equal(by_kind.forces, per_particle.forces)
    np.testing.assert_array_equal(by_kind.spins, per_particle.spins)


def test_stiffness_tables_survive_a_checkpoint():
    """A checkpoint stores kn, ks per particle (N,) (layout unchanged); loading them gives the
    table back and the same run."""
    sim = _two_kind_sim({0: 100.0, 1: 40.0}, {0: 10.0, 1: 4.0})
    sim.run(10)
    d = sim.state_dict()
    assert d["kn"].shape == (120,) and d["ks"].shape == (120,)
    twin = _two_kind_sim(100.0, 10.0)  # other stiffnesses: the checkpoint sets them
    twin.load_state(d)
    assert twin.state.kn.shape == (2,)
    sim.run(10)
    twin.run(10)
    np.testing.assert_array_equal(twin.positions, sim.positions)


def test_labels_are_stored_only_while_the_particles_are_resorted():
    """label / rank are one zero each in id order, (N,) after a re-sort, one zero again once
    unsorted (a checkpoint); the re-sorted run is the plain one in id order."""
    from warpgel.engine.resort import unsort

    sim, _ = _gas()
    plain, _ = _gas()
    assert sim.state.label.shape == (1,) and sim.state.rank.shape == (1,)
    sim.resort()
    assert sim.state.perm is not None and sim.state.label.shape == (sim.n,)
    np.testing.assert_array_equal(sim.state.label.numpy(), sim.state.perm)
    sim.run(20)
    plain.run(20)
    np.testing.assert_array_equal(sim.positions, plain.positions)
    unsort(sim)
    assert sim.state.label.shape == (1,) and sim.state.rank.shape == (1,)


def test_a_cpu_run_allocates_no_spare_position_buffer():
    """The fused step (and its second position buffer, 24 B per particle) is a CUDA default;
    a CPU Simulation fuses only when asked to."""
    sim, _ = _gas()
    assert sim.fuse is False
    sim.run(4)
    assert getattr(sim.state, "x_spare", None) is None
    sim.fuse = True
    sim.run(2)
    assert sim.state.x_spare is not None


@pytest.mark.cuda
def test_cuda_fuses_by_default_only_below_the_size_where_it_pays(monkeypatch):
    """On CUDA the fused step is the default below FUSE_MAX_N particles (launch-bound steps);
    at and above it the spare position buffer (24 B per particle) is not allocated and the
    contacts still run as the two parallel kernels (the serial loop is CPU-only)."""
    import warpgel.engine.simulation as simulation

    s, v = lattice_gas(n_side=4, spacing=3.0)
    for limit, fused in ((s.n + 1, True), (s.n, False)):
        monkeypatch.setattr(simulation, "FUSE_MAX_N", limit)
        sim = Simulation(s, ContactModel(damping=0.0), device="cuda")
        sim.velocities = v
        sim.run(4)
        assert sim.fuse is fused and sim.serial is False
        assert (getattr(sim.state, "x_spare", None) is not None) is fused


def test_the_dem_step_packing_takes_at_most_400_bytes_per_particle():
    """Issue 16: <= 400 B per particle on the CPU. The dem_step packing (random, bonded) at
    N = 2000 has the per-particle make-up of N = 8000 (6.9 candidates and 3.46 pair entries
    in use per particle at both; 393 B here, 392 B at 8000: docs/benchmarks.md). The compact
    candidate rows take start + count (8 B) and 2 int32 entries per pair-table entry."""
    bench = benchmark("dem_step")
    n = 2000
    s, _ = bench.random_packing(n, "cpu")
    model = ContactModel(
        kn=100.0, ks=10.0, friction=0.3, damping=0.7, bond_normal_strength=1e-4, bond_shear_strength=1e-6
    )
    sim = Simulation(s, model, device="cpu", capacity=16, contacts=12)
    sim.install_bonds(eps=0.01)
    sim.run(128)
    nl = sim.neighbors
    rows = nl.start.capacity + nl.count.capacity + nl.items.capacity
    assert rows == 4 * (2 * n + 1) + 8 * sim.table.pair_capacity
    assert bench.device_bytes(sim) / n <= 400
