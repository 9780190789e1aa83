"""Spatial re-sorting during a run (ids kept as labels): a re-sorted CPU run is bit-identical,
in id order, to the same run without re-sorting (positions, velocities, spins, bonds, the
contact list, checkpoints), for bonded DEM with friction, Brownian dynamics with DLVO bonding
and rigid bonds, and a quick-min relaxation stopped by the device reduction."""

import numpy as np

import warpgel as wg
from warpgel.engine import ContactModel, Simulation
from warpgel.engine.resort import reorder
from warpgel.protocols.relax import Relax

from ..brownian.helpers import D0, bd_system, lattice
from .helpers import R, sheared_bonded


def _dem(resort: int = 0):
    return sheared_bonded(300, "cpu", resort)[0]


def _same(a: Simulation, b: Simulation) -> None:
    for name in ("positions", "velocities", "spins", "forces", "torques", "radii", "masses"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    np.testing.assert_array_equal(b.bonds(), a.bonds())
    ca, cb = a.contacts(), b.contacts()
    for k in ca:
        np.testing.assert_array_equal(cb[k], ca[k], err_msg=k)
    assert b.kinetic_energy() == a.kinetic_energy() and b.strain_energy() == a.strain_energy()
    np.testing.assert_array_equal(b.particle_stress(), a.particle_stress())
    np.testing.assert_array_equal(b.coordination_numbers(0.01), a.coordination_numbers(0.01))


def test_resorted_dem_run_is_bit_identical_in_id_order():
    plain = _dem()
    sorted_ = _dem(resort=1)  # a Morton re-sort after every neighbour rebuild
    rng = np.random.default_rng(3)
    for _ in range(5):
        plain.run(300)
        sorted_.run(300)
        reorder(sorted_, rng.permutation(sorted_.n))  # and a random storage order on top
        _same(plain, sorted_)
    assert sorted_.state.perm is not None and plain.diagnostics.rebuilds > 5
    assert plain.broken_bonds == sorted_.broken_bonds and sum(plain.broken_bonds.values()) > 0
    # checkpoints are written in id order: the same state, and a resumed run goes on the same
    d_plain, d_sorted = plain.state_dict(), sorted_.state_dict()
    for name in ("x", "v", "w", "partner", "fs", "bond", "kind", "motion", "inv_mass"):
        np.testing.assert_array_equal(d_sorted[name], d_plain[name], err_msg=name)
    plain.run(200)
    sorted_.run(200)
    _same(plain, sorted_)


def test_resorted_brownian_run_with_rigid_bonds_is_bit_identical():
    m = wg.DLVO(surface_potential=0.0)
    x, L = lattice(5, 1.1 * D0, jitter=0.04 * D0, seed=5)
    runs = [bd_system(x, L, m, seed=9, rigid=True)[0] for _ in range(2)]
    rng = np.random.default_rng(1)
    for _ in range(4):
        for sim in runs:
            sim.run(200)
        reorder(runs[1], rng.permutation(runs[1].n))
    assert runs[0].n_bonds > 20
    for name in ("positions", "spins", "torques"):
        np.testing.assert_array_equal(getattr(runs[1], name), getattr(runs[0], name), err_msg=name)
    np.testing.assert_array_equal(runs[1].bonds(), runs[0].bonds())


def test_quickmin_relaxation_stops_at_the_same_step_when_resorted():
    def relaxed(shuffle: bool):
        rng = np.random.default_rng(2)
        n = 200
        L = R * (4 * np.pi * n / (3 * 0.5)) ** (1 / 3)
        sim = Simulation(
            wg.Structure(rng.uniform(0, L, (n, 3)), R, wg.Box.cube(L)), ContactModel(), device="cpu"
        )
        if shuffle:
            reorder(sim, np.random.default_rng(8).permutation(n))
        res = Relax(mode="quickmin", force_ratio=1e-3, max_steps=3000, length=R).run(sim)
        return sim, res

    (a, ra), (b, rb) = relaxed(False), relaxed(True)
    assert ra.steps == rb.steps < 3000
    np.testing.assert_array_equal(b.positions, a.positions)
    np.testing.assert_array_equal(b.observe(), a.observe())
