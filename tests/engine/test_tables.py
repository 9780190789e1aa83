"""Table growth (candidate rows, contact slots, per-contact history of force terms), the one
claim_slot, and the named status slots."""

import numpy as np
import pytest

import warpgel as wg
from warpgel.engine import ContactModel, Simulation
from warpgel.errors import CapacityError, InputError

from .helpers import R, random_packing

MODEL = ContactModel(
    kn=1e3, ks=3e2, friction=0.3, damping=0.5, bond_normal_strength=1e-3, bond_shear_strength=1e-4
)


def _compressing_run(capacity, contacts, chunk, ask=False):
    """A dilute packing whose radii grow from 0.6 R to 1.56 R in 25 stages (bonds installed
    at stage 5): candidate rows and contact rows fill up as it densifies. ask: keep the
    candidate room given (grow_tables; otherwise the first rebuild sizes it)."""
    rng = np.random.default_rng(11)
    n = 300
    L = R * (4 * np.pi * n / (3 * 0.25)) ** (1 / 3)
    s = wg.Structure(rng.uniform(0, L, (n, 3)), 0.6 * R, wg.Box.cube(L))
    sim = Simulation(s, MODEL, device="cpu", capacity=capacity, contacts=contacts, skin=0.1 * R)
    if ask:
        sim.grow_tables(capacity=capacity)
    sim.dt = 0.2 * sim.critical_dt()
    sizes = []
    for k in range(25):
        sim.set_radii(np.full(n, 0.6 * R * (1 + 0.04 * k)), update_mass=False)
        sim.run(40, chunk=chunk)
        if k == 5:
            sim.install_bonds(eps=0.01)
        sizes.append((sim.capacity, sim.n_slots))
    return sim, sizes


def test_growing_tables_give_bit_identical_results():
    big, big_sizes = _compressing_run(64, 32, chunk=64, ask=True)
    tiny, tiny_sizes = _compressing_run(1, 4, chunk=1)
    assert set(big_sizes) == {(64, 32)}  # never needed to grow
    caps, slots = zip(*tiny_sizes, strict=True)
    assert caps[0] > 1 and slots[-1] > 4  # both tables grew ...
    assert slots[5] == 4 < slots[-1]  # ... the contact rows after bonds and shear history existed
    assert tiny.n_bonds > 0 and np.any(tiny.table.fs.numpy() != 0)
    np.testing.assert_array_equal(tiny.positions, big.positions)
    np.testing.assert_array_equal(tiny.velocities, big.velocities)
    np.testing.assert_array_equal(tiny.spins, big.spins)
    np.testing.assert_array_equal(tiny.bonds(), big.bonds())
    assert tiny.broken_bonds == big.broken_bonds


def test_grow_tables_on_request_keeps_history_and_results():
    def sim_with(growth_at):
        sim = Simulation(random_packing(n=250, phi=0.45, seed=2), MODEL, device="cpu")
        sim.install_bonds(eps=0.01)
        for k in range(6):
            if k == growth_at:
                rows = sim.table.partner.numpy(), sim.table.fs.numpy(), sim.table.bond.numpy()
                sim.grow_tables(capacity=sim.capacity + 7, contacts=sim.n_slots + 5)
                p, f, b = sim.table.partner.numpy(), sim.table.fs.numpy(), sim.table.bond.numpy()
                w = rows[0].shape[1]
                # history in place, free slots padded at the row ends
                assert np.array_equal(p[:, :w], rows[0]) and np.all(p[:, w:] == -1)
                assert np.array_equal(f[:, :w], rows[1]) and np.all(f[:, w:] == 0)
                assert np.array_equal(b[:, :w], rows[2]) and np.all(b[:, w:] == 0)
            sim.run(50)
        return sim

    a, b = sim_with(None), sim_with(3)
    assert (b.capacity, b.n_slots) == (a.capacity + 7, a.n_slots + 5)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.velocities, b.velocities)
    with pytest.raises(InputError, match="only grow"):
        b.grow_tables(contacts=2)
    with pytest.raises(InputError, match="integer"):
        b.grow_tables(capacity=0)


def _rigid_bd(contacts: int, grow_at: int | None = None):
    """Brownian coagulation of a jittered lattice with rigid bonds (BondBending history)."""
    from warpgel import engine
    from warpgel.protocols.coagulation import setup as bd_setup

    from ..brownian.helpers import D0, A, lattice

    x, L = lattice(5, 1.08 * D0, jitter=0.03 * D0, seed=4)
    pot = wg.DLVO(surface_potential=0.0)
    dt = bd_setup.time_step(pot, A, bonding=True).dt
    k = engine.bond_stiffness(dt, A)
    s = wg.Structure(x, A, wg.Box.cube(L))
    sim = bd_setup.simulation(
        s,
        dt=dt,
        bond_k=k,
        bond_shear_k=0.5 * k,
        reach=pot.cutoff() - D0,
        skin=0.1 * D0,
        device="cpu",
        seed=3,
        contacts=contacts,
    )
    sim.add_force(engine.DLVOForce(sim, pot))
    bending = engine.BondBending(sim)
    sim.add_force(bending)
    sim.integrator = engine.BrownianIntegrator(sim, seed=3)
    for k in range(10):
        if k == grow_at:
            theta = bending.theta.numpy()
            sim.grow_tables(contacts=sim.n_slots + 3)
            assert np.array_equal(bending.theta.numpy()[:, : theta.shape[1]], theta)
            assert np.all(bending.owner.numpy()[:, theta.shape[1] :] == -1)
        sim.run(64, chunk=16)
    return sim, bending


def test_bending_history_grows_with_the_contact_table():
    ref, _ = _rigid_bd(32)
    grown_auto, term = _rigid_bd(4)
    grown_asked, _ = _rigid_bd(32, grow_at=5)
    assert ref.n_slots == 32 and grown_auto.n_slots > 4 and grown_asked.n_slots == 35
    assert term.theta.shape == grown_auto.table.partner.shape
    assert ref.n_bonds > 20 and np.any(term.theta.numpy() != 0)
    for sim in (grown_auto, grown_asked):
        np.testing.assert_array_equal(sim.positions, ref.positions)
        np.testing.assert_array_equal(sim.spins, ref.spins)
        np.testing.assert_array_equal(sim.bonds(), ref.bonds())


def test_slot_overflow_of_claim_slot_raises_in_every_caller():
    s = random_packing(n=200, phi=0.5)
    with pytest.raises(CapacityError, match="contact slots exceeded"):  # contact_forces
        Simulation(s, ContactModel(), device="cpu", contacts=2).run(1)
    with pytest.raises(CapacityError, match="contact slots exceeded"):  # install_bonds
        Simulation(s, ContactModel(), device="cpu", contacts=1).install_bonds(eps=0.01)
    pairs = [[0, 1], [0, 2], [0, 3]]  # bond_pairs: three bonds on particle 0, one slot
    with pytest.raises(CapacityError, match="contact slots exceeded at particle 0"):
        Simulation(wg.Structure(s.positions, s.radii, s.box, bonds=pairs), device="cpu", contacts=1)


def test_claim_slot_records_the_fullest_row():
    # a star: particle 0 bonded to 5 others, so its row holds 5 contacts
    s = random_packing(n=40, phi=0.1)
    sim = Simulation(s, ContactModel(), device="cpu", contacts=16)
    sim.bond_pairs([[0, k] for k in range(1, 6)])
    assert sim.status.named()["MAX_SLOTS"] == 5
    assert np.count_nonzero(sim.table.partner.numpy()[0] >= 0) == 5


def test_status_names_round_trip():
    from warpgel.kernels import status as ks

    slots = list(ks.NAMES.values())
    assert len(set(slots)) == len(slots) and 0 not in slots and max(slots) < ks.SIZE
    for name, slot in ks.NAMES.items():
        assert getattr(ks, name) == slot
    # the host reads each name from its slot
    sim = Simulation(random_packing(n=20, phi=0.1), ContactModel(), device="cpu")
    values = np.zeros(ks.SIZE, dtype=np.int32)
    values[ks.BROKEN_TENSILE], values[ks.BROKEN_SHEAR], values[ks.REBUILDS] = 3, 4, 5
    sim.status.load(values)
    named = sim.status.named()
    assert (named["BROKEN_TENSILE"], named["BROKEN_SHEAR"], named["REBUILDS"]) == (3, 4, 5)
    assert sim.broken_bonds == {"tensile": 3, "shear": 4}
    # a kernel writes the slot of its name: rebuilds count into REBUILDS
    sim.run(1)
    assert sim.status.named()["REBUILDS"] == 6 == sim.diagnostics.rebuilds


@pytest.mark.parametrize("size", [8, 9])
def test_checkpoint_status_of_older_versions_loads(size):
    from warpgel.kernels import status as ks

    sim = Simulation(random_packing(n=30, phi=0.2), ContactModel(), device="cpu")
    sim.run(5)
    d = sim.state_dict()
    d["status"] = d["status"][:size].copy()
    other = Simulation(random_packing(n=30, phi=0.2), ContactModel(), device="cpu")
    other.load_state(d)
    s = other.status.read()
    assert s.shape == (ks.SIZE,) and np.all(s[size:] == 0)
    assert np.array_equal(s[:size], sim.status.read()[:size])
    d["status"] = np.zeros(ks.SIZE + 1, dtype=np.int32)
    with pytest.raises(InputError, match="status"):
        other.load_state(d)


def test_in_run_growth_of_the_totals_leaves_room_from_the_second_growth_on():
    """The pair table / candidate entries passing 85 % during a run: the first growth as at
    a host rebuild (fill ~83 %: a settled packing keeps its memory), later ones to fill 2/3
    (a system that keeps gaining contacts regrows every ~30 %, not every ~2 %)."""
    from warpgel.engine.status import TOTAL_GROW_AT, grown_total, regrown_total

    used = 100_000
    assert regrown_total(used, 0) == grown_total(used)
    assert 0.8 < used / regrown_total(used, 0) < TOTAL_GROW_AT
    for earlier in (1, 5):
        later = regrown_total(used, earlier)
        assert used / later < 0.67
        assert TOTAL_GROW_AT * later / used > 1.25  # the next growth after >= 25 % more entries
