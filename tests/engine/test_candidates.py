"""Compact (CSR) candidate rows: complete, id-sorted, sized with the pair table, grown without
changing a result, and an overflow between two checks raises."""

import numpy as np
import pytest

import warpgel as wg
from warpgel import placement
from warpgel.engine import ContactModel, Simulation
from warpgel.engine import contacts as engine_contacts
from warpgel.errors import CapacityError

from .helpers import R, random_packing

MODEL = ContactModel(kn=1e3, ks=3e2, friction=0.3, damping=0.0)


def _partners(sim):
    """Row i as partner ids (the rows hold pair ids: partner = pa + pb - i)."""
    a, b = sim.table.pair_a.numpy(), sim.table.pair_b.numpy()
    return [a[row] + b[row] - i for i, row in enumerate(sim.neighbors.host_rows())]


def _brute_candidates(s, reach):
    """Pairs with surface gap below `reach` [m], minimum image: {i: sorted partners}."""
    x, r = s.positions, s.radii
    out = {i: [] for i in range(s.n)}
    for i in range(s.n):
        d = np.linalg.norm(s.box.minimum_image(x - x[i]), axis=1)
        for j in np.flatnonzero(d < r[i] + r + reach):
            if j != i:
                out[i].append(int(j))
    return out


@pytest.mark.parametrize(
    "edges, periodic",
    [
        ((9.0, 7.0, 8.0), (True, True, True)),
        ((9.0, 7.0, 8.0), (True, False, True)),
        ((9.0, 7.0, 8.0), (False, False, False)),
        ((4.3, 5.5, 9.0), (True, True, True)),  # 1 and 2 cells along x and y
    ],
)
@pytest.mark.parametrize("columns", [1, 3, 9])  # neighbour-cell columns per count thread (GPU: 1)
def test_rows_are_compact_id_sorted_and_complete(rng, edges, periodic, columns):
    L = np.array(edges) * R
    x = rng.uniform(0.01, 0.99, (60, 3)) * L
    r = rng.uniform(0.4, 0.9, 60) * R
    s = wg.Structure(x, r, wg.Box(L, periodic))
    sim = Simulation(s, ContactModel(), device="cpu", dt=1e-30, safety=1.0, skin=0.3 * R)
    sim.neighbors.count_columns = columns
    sim.step()
    nl = sim.neighbors
    count, start = nl.count.numpy(), nl.start.numpy()
    np.testing.assert_array_equal(start, np.r_[0, np.cumsum(count)])  # one row after another
    assert start[-1] <= nl.entries
    want = _brute_candidates(s, sim.skin + sim.reach)
    for i, row in enumerate(_partners(sim)):
        assert np.all(np.diff(row) > 0)  # sorted by partner id, no pair twice
        assert row.tolist() == want[i]


def _converging(device, capacity=1, pairs_per_particle=4, floor=None):
    """A dilute suspension (Phi = 0.1, no overlaps) whose velocities point at the box centre
    (v = -(x - L/2) * 8e6 1/s): the candidates grow from ~1 to ~3 per particle within 1000
    steps."""
    s = placement.random_suspension(300, 0.1, 2 * R, seed=3, min_gap=0.1 * R)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(engine_contacts, "PAIRS_PER_PARTICLE", pairs_per_particle)
        sim = Simulation(s, MODEL, device=device, safety=0.2, capacity=capacity)
    if floor is not None:
        sim.grow_tables(capacity=floor)  # room asked for: kept
    sim.velocities = -(s.positions - s.box.L / 2) * 8e6
    return sim


def test_entries_grow_during_a_run_and_change_no_result(device):
    """Start tiny (room 1 per particle, a pair table of 64 entries): the first rebuild grows
    the entries (and repeats itself), the per-chunk checks grow them with the pair table as
    the suspension converges; the run is bit-identical to one whose room never changed."""
    big = _converging(device, floor=64)
    tiny = _converging(device, capacity=1, pairs_per_particle=0)
    tiny.run(0)  # the first rebuild: room for the candidates found, at least 2 per pair entry
    first = tiny.neighbors.entries
    assert first == tiny.neighbors.room(tiny.table.pair_capacity) < 64 * tiny.n
    sizes = []
    for _ in range(20):
        big.run(50, chunk=5)
        tiny.run(50, chunk=5)
        sizes.append(tiny.neighbors.entries)
    assert sizes[-1] > 2 * first  # grew during the run, at the per-chunk checks
    assert big.neighbors.entries == 64 * big.n  # never had to grow
    assert tiny.status.named()["CANDIDATE_ENTRIES"] > first  # more candidates than at the start
    for name in ("positions", "velocities", "spins", "forces"):
        np.testing.assert_array_equal(getattr(tiny, name), getattr(big, name))
    assert tiny.diagnostics.rebuilds == big.diagnostics.rebuilds  # growth needs no rebuild


def test_a_host_rebuild_that_overflows_grows_and_repeats(device):
    """A dense packing (~4.6 candidates per particle) with room for 1: the host rebuild before
    the run grows the entries, repeats itself (uncounted) and gives the big run's result."""
    s = random_packing(n=250, phi=0.45, seed=2)
    tiny = Simulation(s, MODEL, device=device, capacity=1)
    big = Simulation(s, MODEL, device=device, capacity=64)
    big.grow_tables(capacity=64)
    for sim in (tiny, big):
        sim.run(30)
    assert tiny.neighbors.entries > tiny.status.named()["CANDIDATE_ENTRIES"] > 4 * tiny.n
    np.testing.assert_array_equal(tiny.positions, big.positions)
    np.testing.assert_array_equal(tiny.velocities, big.velocities)
    assert tiny.diagnostics.rebuilds == big.diagnostics.rebuilds
    assert tiny.status.named()["CANDIDATE_OVERFLOW"] == 0


def test_the_first_rebuild_sizes_a_generous_guess_down():
    """capacity= is a guess until the first rebuild: 2 entries per pair-table entry after."""
    sim = Simulation(random_packing(n=200, phi=0.3), MODEL, device="cpu", capacity=64)
    assert sim.neighbors.entries == 64 * sim.n
    sim.run(1)
    assert sim.neighbors.entries == 2 * sim.table.pair_capacity < 64 * sim.n
    assert sim.capacity == -(-sim.neighbors.entries // sim.n)  # mean room, rounded up


def test_an_overflow_between_two_checks_raises(device):
    """The converging suspension with a pair table of 64 entries and one check per 1000
    steps: a rebuild inside the chunk finds more candidates than the entries hold (rows left
    empty, not truncated; no crash), and the check after the chunk raises."""
    sim = _converging(device, pairs_per_particle=0)
    with pytest.raises(CapacityError, match="neighbour capacity exceeded"):
        sim.run(1000, chunk=1000)
    assert sim.status.named()["CANDIDATE_OVERFLOW"] > sim.neighbors.entries
    assert np.all(np.isfinite(sim.positions))


def test_a_resort_moves_whole_rows():
    """After a re-sort each particle (by id) keeps its candidates (by id)."""
    sim = Simulation(random_packing(n=200, phi=0.4, seed=4), MODEL, device="cpu")
    sim.run(5)
    before = {i: set(p.tolist()) for i, p in enumerate(_partners(sim))}
    sim.resort()
    perm = sim.state.perm  # id of the particle stored at k
    after = {int(perm[k]): {int(perm[j]) for j in p} for k, p in enumerate(_partners(sim))}
    assert after == before
