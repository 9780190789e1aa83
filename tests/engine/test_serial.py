"""The serial contact loop (kernels/serial.py, the CPU default) against the two-pass pair
pass + gather of CUDA, both on the CPU: the same trajectories to the bit for bonded DEM with
friction, bond failure, prescribed walls and a storage re-sort; for Brownian dynamics with
DLVO bonding and rigid bonds (a force term that opens contacts between the steps); and for a
quick-min growth relaxation in which most contacts open during the run."""

import numpy as np
import pytest

import warpgel as wg
from warpgel.engine import ContactModel, Simulation
from warpgel.engine.resort import reorder
from warpgel.protocols.relax import Relax

from ..brownian.helpers import D0, bd_system, lattice
from .helpers import R, sheared_bonded


def _same(a: Simulation, b: Simulation) -> None:
    for name in ("positions", "velocities", "spins", "forces", "torques"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    da, db = a.state_dict(), b.state_dict()
    for k in ("partner", "fs", "bond"):  # slot rows, histories, bonds in slot order
        np.testing.assert_array_equal(db[k], da[k], err_msg=k)
    assert a.status.read().tolist() == b.status.read().tolist()  # counters, fill levels


def _dem(serial: bool, resort: int = 0) -> Simulation:
    sim, rng = sheared_bonded(300, "cpu", resort)
    sim.serial = serial
    sim.velocities = rng.normal(scale=1e-3, size=(sim.n, 3))
    return sim


def test_serial_is_the_cpu_default():
    sim = _dem(True)
    assert Simulation(sim.structure(), ContactModel(), device="cpu").serial is True
    sim.serial = False
    assert sim.serial is False


@pytest.mark.parametrize("resort", [0, 1], ids=["plain", "resorted"])
def test_serial_dem_is_bit_identical_to_two_passes(resort):
    serial, two = _dem(True, resort), _dem(False, resort)
    rng = np.random.default_rng(3)
    pairs = []
    for _ in range(4):
        for sim in (serial, two):
            sim.run(250, chunk=16)
        c = serial.contacts()
        pairs.append({(int(i), int(j)) for i, j in zip(c["i"], c["j"], strict=True)})
        if resort:  # a random storage order on top of the Morton re-sorts
            order = rng.permutation(serial.n)
            reorder(serial, order)
            reorder(two, order)
        _same(serial, two)
    assert serial.diagnostics.rebuilds == two.diagnostics.rebuilds > 3
    assert sum(serial.broken_bonds.values()) > 0 and serial.broken_bonds == two.broken_bonds
    assert pairs[0] - pairs[-1] and pairs[-1] - pairs[0]  # contacts closed and opened


def test_serial_brownian_with_dlvo_bonding_is_bit_identical():
    m = wg.DLVO(surface_potential=0.0)
    x, L = lattice(5, 1.1 * D0, jitter=0.04 * D0, seed=5)
    runs = [bd_system(x, L, m, seed=9, rigid=True)[0] for _ in range(2)]
    assert runs[0].serial
    runs[1].serial = False
    bonds = []
    for _ in range(4):
        for sim in runs:
            sim.run(150)
        bonds.append(runs[0].n_bonds)
        _same(runs[0], runs[1])
    assert bonds[-1] > bonds[0] > 0  # the DLVO term bonded pairs during the run


def test_serial_quickmin_growth_is_bit_identical():
    def grown(serial: bool):
        rng = np.random.default_rng(2)
        n = 250
        L = R * (4 * np.pi * n / (3 * 0.55)) ** (1 / 3)
        s = wg.Structure(rng.uniform(0, L, (n, 3)), R / 3, wg.Box.cube(L))
        sim = Simulation(s, ContactModel(kn=100.0, ks=10.0, friction=0.3), device="cpu")
        sim.serial = serial
        relax = Relax(mode="quickmin", force_ratio=None, overlap=2e-3, max_steps=800, length=R)
        steps = []
        for k in (2, 3):
            sim.set_radii(np.full(n, R * k / 3))
            steps.append(relax.run(sim).steps)
        return sim, steps

    (a, sa), (b, sb) = grown(True), grown(False)
    assert sa == sb
    _same(a, b)
    assert a.coordination() > 3  # the contacts opened during the growth (may rebuild a: after _same)
