"""Bit-for-bit reproducibility, checkpoint resume, and clear errors on bad input."""

import math

import numpy as np
import pytest

import warpgel as wg
from warpgel.engine import ContactModel, Simulation
from warpgel.errors import CapacityError, FileFormatError, InputError

from .helpers import R, random_packing

MODEL = ContactModel(
    kn=1e3, ks=3e2, friction=0.3, damping=0.5, bond_normal_strength=1e-7, bond_shear_strength=1e-8
)


def _sim(device="cpu", seed=0):
    s = random_packing(n=250, phi=0.4, seed=seed)
    sim = Simulation(s, MODEL, device=device)
    sim.install_bonds(eps=0.01)
    sim.velocities = np.random.default_rng(seed).normal(scale=0.05, size=(sim.n, 3))
    return sim


def test_same_input_repeats_bit_for_bit():
    a, b = _sim(), _sim()
    a.run(300)
    b.run(300)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.velocities, b.velocities)
    np.testing.assert_array_equal(a.spins, b.spins)


def test_resume_from_checkpoint_equals_uninterrupted(tmp_path, device):
    ref = _sim(device)
    ref.run(400)
    part = _sim(device)
    part.run(200)
    path = part.save_checkpoint(tmp_path / "ck.h5")
    resumed = Simulation.from_checkpoint(path, device=device)
    assert resumed.step_count == 200 and resumed.dt == part.dt
    resumed.run(200)
    np.testing.assert_array_equal(resumed.positions, ref.positions)
    np.testing.assert_array_equal(resumed.velocities, ref.velocities)
    np.testing.assert_array_equal(resumed.spins, ref.spins)
    np.testing.assert_array_equal(resumed.bonds(), ref.bonds())
    assert resumed.broken_bonds == ref.broken_bonds
    assert sum(ref.broken_bonds.values()) > 0  # the run did break bonds


def test_checkpoint_is_atomic_and_corrupt_files_are_rejected(tmp_path):
    sim = _sim()
    path = sim.save_checkpoint(tmp_path / "ck.h5")
    assert not list(tmp_path.glob(".*tmp"))
    bad = tmp_path / "bad.h5"
    bad.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(FileFormatError, match="bad.h5"):
        Simulation.from_checkpoint(bad)
    with pytest.raises(FileFormatError, match="no such file"):
        Simulation.from_checkpoint(tmp_path / "missing.h5")


def test_rejects_particles_outside_closed_box():
    with pytest.raises(InputError, match="outside the non-periodic box"):
        wg.Structure([[0.5, 0.5, 1.5]], 0.1, wg.Box((1, 1, 1), periodic=(True, True, False)))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_rejects_non_finite_positions(bad):
    with pytest.raises(InputError, match="NaN or infinite"):
        wg.Structure([[0.5, bad, 0.5]], 0.1, wg.Box.cube(1.0))


def test_rejects_negative_radius():
    with pytest.raises(InputError, match="radii must be finite and positive"):
        wg.Structure([[0.5, 0.5, 0.5]], -0.1, wg.Box.cube(1.0))


@pytest.mark.parametrize(
    "field,value,msg",
    [
        ("kn", -1.0, "normal stiffness"),
        ("ks", -1.0, "shear stiffness"),
        ("density", 0.0, "density"),
        ("damping", 1.5, "damping"),
    ],
)
def test_rejects_bad_material(field, value, msg):
    s = random_packing(n=20, phi=0.1)
    with pytest.raises(InputError, match=msg):
        Simulation(s, ContactModel(**{field: value}), device="cpu")


def test_rejects_time_step_above_critical():
    s = random_packing(n=20, phi=0.1)
    sim = Simulation(s, ContactModel(), device="cpu")
    with pytest.raises(InputError, match="exceeds the critical step"):
        sim.dt = 1.5 * sim.critical_dt()
    with pytest.raises(InputError, match="exceeds the critical step"):
        Simulation(s, ContactModel(), device="cpu", dt=2 * sim.critical_dt())


def test_contact_capacity_overflow_raises(device):
    """(The candidate rows: tests/engine/test_candidates.py, an overflow within a run.)"""
    s = random_packing(n=200, phi=0.5)
    with pytest.raises(CapacityError, match="contact slots exceeded"):
        Simulation(s, ContactModel(), device=device, contacts=2).run(1)


def test_diverging_run_stops_with_a_message():
    s = random_packing(n=50, phi=0.3)
    sim = Simulation(s, ContactModel(), device="cpu")
    v = np.zeros((sim.n, 3))
    sim.velocities = v
    sim.set_external_force(np.full(3, 1e308))  # overflows the velocity to inf
    with pytest.raises(wg.DivergenceError, match="diverged"):
        sim.run(50)


def test_box_too_small_for_interaction_range():
    x = np.array([[0.1, 0.1, 0.1]]) * R
    with pytest.raises(InputError, match="shorter than twice"):
        Simulation(wg.Structure(x, R, wg.Box.cube(3 * R)), ContactModel(), device="cpu")


def test_density_scaling_is_explicit_and_reported():
    s = random_packing(n=20, phi=0.1)
    base = Simulation(s, ContactModel(), device="cpu")
    scaled = Simulation(s, ContactModel(), device="cpu", density_scaling=100.0)
    assert scaled.critical_dt() == pytest.approx(10 * base.critical_dt(), rel=1e-12)
    assert scaled.info()["density_scaling"] == 100.0
    assert math.isclose(scaled.masses[0], 100 * base.masses[0])


@pytest.mark.cuda
def test_cuda_graph_replay_equals_plain_launches():
    a = _sim("cuda")
    b = _sim("cuda")
    b.use_graph = False
    a.run(640)
    b.run(640)
    assert a.diagnostics.rebuilds == b.diagnostics.rebuilds > 1
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.velocities, b.velocities)


@pytest.mark.cuda
def test_cuda_matches_cpu_closely():
    a = _sim("cpu")
    b = _sim("cuda")
    a.run(200)
    b.run(200)
    # same arithmetic, different FMA contraction: agreement to round-off growth
    np.testing.assert_allclose(b.positions, a.positions, rtol=0, atol=1e-6 * R)
