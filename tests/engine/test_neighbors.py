"""Periodic contact detection against brute force; history across neighbour rebuilds."""

import numpy as np
import pytest

import warpgel as wg
from warpgel.engine import ContactModel, Simulation

from .helpers import R, brute_pairs, random_packing


def _engine_pairs(sim):
    c = sim.contacts()
    return set(zip(c["i"].tolist(), c["j"].tolist(), strict=True))


@pytest.mark.parametrize("periodic", [(True, True, True), (True, False, True), (False, False, False)])
def test_contacts_equal_bruteforce_minimum_image(device, rng, periodic):
    L = np.array([9.0, 7.0, 8.0]) * R
    n = 120
    x = rng.uniform(0, 1, (n, 3)) * L
    # particles straddling faces, edges and corners
    corners = np.array([[0.1, 0.1, 0.1], [-0.2, 0.3, -0.1], [0.0, -0.3, 0.4], [0.3, 0.0, -0.35]]) * R
    x[:4] = np.mod(corners, L)
    x[4:8] = np.mod(-corners + 1e-9, L)
    for a in range(3):
        if not periodic[a]:
            x[:, a] = np.clip(x[:, a], 1e-3 * R, L[a] - 1e-3 * R)
    s = wg.Structure(x, R, wg.Box(L, periodic))
    sim = Simulation(s, ContactModel(), device=device, dt=1e-30, safety=1.0, capacity=64, contacts=32)
    sim.step()
    assert _engine_pairs(sim) == brute_pairs(s)


def test_rectangular_box_with_mixed_radii(device, rng):
    L = np.array([12.0, 7.5, 9.3]) * R
    x = rng.uniform(0, 1, (150, 3)) * L
    r = rng.uniform(0.5, 1.5, 150) * R
    s = wg.Structure(x, r, wg.Box(L))
    sim = Simulation(s, ContactModel(), device=device, dt=1e-30, safety=1.0, capacity=64, contacts=32)
    sim.step()
    assert _engine_pairs(sim) == brute_pairs(s)


def test_forces_identical_for_rebuild_every_step_or_every_50(device):
    s = random_packing(n=300, phi=0.45, seed=3)
    model = ContactModel(kn=1e3, ks=4e2, friction=0.4, damping=0.3)

    def make(skin):
        sim = Simulation(s, model, device=device, skin=skin, capacity=128, graph=False)
        sim.dt = 0.1 * sim.critical_dt()
        return sim

    every = make(0.2 * R)
    rare = make(3.0 * R)  # so wide that only the explicit requests rebuild it
    for k in range(300):
        every.request_rebuild()
        every.step()
        if k % 50 == 0:
            rare.request_rebuild()
        rare.step()
    assert every.diagnostics.rebuilds >= 300
    assert rare.diagnostics.rebuilds < 15  # mostly the explicit requests
    c = rare.contacts()
    assert np.any(np.linalg.norm(c["shear_force"], axis=1) > 0)
    np.testing.assert_array_equal(every.forces, rare.forces)
    np.testing.assert_array_equal(every.positions, rare.positions)
    np.testing.assert_array_equal(every.spins, rare.spins)


def test_skin_triggers_rebuild_and_never_misses_contacts(device):
    s = random_packing(n=300, phi=0.4, seed=5)
    sim = Simulation(s, ContactModel(damping=0.0), device=device, skin=0.05 * R)
    for _ in range(10):
        sim.run(19)
        before = sim.structure()
        sim.step()
        assert _engine_pairs(sim) == brute_pairs(before)
    assert sim.diagnostics.rebuilds > 2


@pytest.mark.parametrize("edge", [4.3, 5.5])
def test_boxes_of_one_or_two_cells_per_axis(device, rng, edge):
    """Periodic axes with 1 or 2 cells visit each distinct cell once (no doubled pairs)."""
    L = np.array([edge, edge, 9.0]) * R
    x = np.array([[0.2, 0.2, 0.5], [2.3, 0.3, 0.6], [0.3, 2.4, 3.0], [edge - 0.2, edge - 0.3, 5.2]]) * R
    s = wg.Structure(np.mod(x, L), R, wg.Box(L))
    sim = Simulation(s, ContactModel(), device=device, dt=1e-30, safety=1.0, skin=0.1 * R)
    assert min(sim.neighbors.grid.dims[:2]) <= 2
    sim.step()
    assert _engine_pairs(sim) == brute_pairs(s)
    nl = sim.neighbors
    assert np.all(nl.count.numpy() == [len({j for j in row if j >= 0}) for row in nl.host_rows()])


def test_crowded_cell_loses_no_pair(device, rng):
    """Small particles crowded into one cell of a grid sized by a big one: no pair is lost (the
    compact cell list has no per-cell capacity)."""
    L = np.full(3, 16.0) * R
    small = 0.12 * R
    g = np.stack(np.meshgrid(*[np.arange(5)] * 3, indexing="ij"), -1).reshape(-1, 3)
    spread = (g * 3.0 + 1.0) * R  # 125 small particles spread over the box
    crowd = 4.0 * R + g * 2.05 * small  # the same particles packed into one 1 R cube
    x = np.vstack([[[12.0, 12.0, 12.0]], spread]) * 1.0
    x[0] *= R
    r = np.r_[2.0 * R, np.full(len(g), small)]
    s = wg.Structure(x, r, wg.Box(L))
    sim = Simulation(s, ContactModel(), device=device, dt=1e-30, safety=1.0, capacity=160, contacts=32)
    sim.positions = np.vstack([x[:1], crowd])
    sim.step()
    assert sim.status.named()["CELL_OCCUPANCY"] >= len(g)  # the 125 small ones share one cell
    assert _engine_pairs(sim) == brute_pairs(sim.structure())
