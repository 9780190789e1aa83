"""Device loops (warpgel/engine/loops.py) and the relaxations that use them: the same steps,
the same stop decisions and the same bits as the host-stepped loop, on the CPU (the flag read
on the host) and on CUDA (one captured graph with a while node)."""

import numpy as np
import pytest

from warpgel.engine import ContactModel, Simulation
from warpgel.protocols.relax import Relax

from .helpers import random_packing


def _grown(device, loops: bool, seed=3):
    """A random packing whose radii grow by 30 %: overlapping, then relaxed by quick-min."""
    s = random_packing(n=600, phi=0.4, seed=seed)
    sim = Simulation(s, ContactModel(kn=100.0, ks=10.0, damping=0.7), device=device, contacts=12)
    sim.device_loops = loops
    sim.run(2)
    sim.set_radii(sim.radii * 1.3)
    return sim


@pytest.mark.parametrize(
    "relax",
    [
        Relax(mode="quickmin", force_ratio=1e-2, overlap=1e-4, check_every=32, max_steps=6000),
        Relax(mode="quickmin", force_ratio=None, overlap=1e-3, check_every=16, max_steps=3000, min_steps=5),
        Relax(mode="quickmin", force_ratio=1e-9, overlap=None, check_every=64, max_steps=1000),  # the cap
        Relax(
            mode="descent",
            force_ratio=1e-2,
            overlap=1e-4,
            use_mean_overlap=True,
            check_every=8,
            max_steps=2000,
        ),
    ],
    ids=["both-rules", "free-rule", "cap", "descent-mean"],
)
def test_a_device_loop_relaxation_is_the_host_loop(device, relax):
    host, dev = _grown(device, False), _grown(device, True)
    a, b = relax.run(host), relax.run(dev)
    assert (a.steps, a.reason) == (b.steps, b.reason)
    assert a.state == b.state
    assert host.step_count == dev.step_count and host.time == dev.time
    assert np.array_equal(host.positions, dev.positions)
    assert np.array_equal(host.velocities, dev.velocities)
    assert host.diagnostics.rebuilds == dev.diagnostics.rebuilds
    if relax.max_steps == 1000:
        assert a.reason == "cap"
    else:
        assert a.steps > 4 * relax.check_every  # several chunks ran in a loop


def test_growing_tables_give_the_host_loop_result(device):
    """Contact rows of 8 slots that must grow to 20 as the radii grow 25 %: the same result."""
    sims = []
    for loops in (False, True):
        s = random_packing(n=400, phi=0.45, seed=5)
        sim = Simulation(s, ContactModel(kn=100.0, ks=10.0), device=device, contacts=8)
        sim.device_loops = loops
        sim.run(1)
        sim.set_radii(sim.radii * 1.25)
        sims.append(sim)
    relax = Relax(mode="quickmin", force_ratio=1e-2, overlap=1e-4, check_every=16, max_steps=4000)
    a, b = (relax.run(sim) for sim in sims)
    assert sims[1].n_slots > 8 and sims[1].n_slots == sims[0].n_slots
    assert (a.steps, a.reason, a.state) == (b.steps, b.reason, b.state)
    assert np.array_equal(sims[0].positions, sims[1].positions)


@pytest.mark.parametrize("slot", ["MAX_SLOTS", "MAX_PAIRS", "CANDIDATE_ENTRIES", "NON_FINITE"])
def test_the_guard_hands_back_where_the_host_check_acts(slot):
    """A fill level past its growth threshold (or an error slot) stops the loop after the chunk
    it appears in; the host check then grows the table (or raises)."""
    from warpgel.kernels import status as ks

    from warpgel.errors import DivergenceError

    sim = Simulation(random_packing(n=300, phi=0.3, seed=2), ContactModel(), device="cpu", contacts=16)
    sim.run(1)
    before = (sim.n_slots, sim.table.pair_capacity, sim.neighbors.entries)
    v = sim.status.read()
    v[getattr(ks, slot)] = {"MAX_SLOTS": 13, "MAX_PAIRS": before[1], "CANDIDATE_ENTRIES": before[2]}.get(
        slot, 5
    )
    sim.status.array.assign(v)
    if slot == "NON_FINITE":
        with pytest.raises(DivergenceError):
            sim.run_until(4, 10, lambda ctx, loop: None)
        assert sim.step_count == 5  # one chunk, then the host check
        return
    assert sim.run_until(4, 10, lambda ctx, loop: None) == 1
    after = (sim.n_slots, sim.table.pair_capacity, sim.neighbors.entries)
    grew = {"MAX_SLOTS": 0, "MAX_PAIRS": 1, "CANDIDATE_ENTRIES": 2}[slot]
    assert after[grew] > before[grew]
    assert sim.run_until(4, 3, lambda ctx, loop: None) == 3  # grown: the loop runs on


def test_run_until_counts_chunks_and_honours_the_budget():
    s = random_packing(n=200, phi=0.3, seed=1)
    sim = Simulation(s, ContactModel(), device="cpu")
    sim.run(1)
    t0 = sim.time
    assert sim.run_until(8, 5, lambda ctx, loop: None) == 5  # nothing stops it: the budget does
    assert sim.step_count == 41 and sim.time == pytest.approx(t0 + 40 * sim.dt, rel=1e-12)
    assert sim.run_until(128, 1, lambda ctx, loop: None) == 1 and sim.step_count == 169
    with pytest.raises(ValueError):
        sim.run_until(0, 5, lambda ctx, loop: None)
    from warpgel.engine.loops import MAX_CHUNKS

    assert sim.run_until(2, 10 * MAX_CHUNKS) == MAX_CHUNKS  # the host gets control back


def test_recorders_keep_the_host_loop(monkeypatch):
    """A recorder needs every observation on the host: no relaxation loop runs on the device
    then, and each check is an event."""
    sim = _grown("cpu", True)
    loops = []
    orig = Simulation.run_until

    def counted(self, *a, **k):
        loops.append(a)
        return orig(self, *a, **k)

    monkeypatch.setattr(Simulation, "run_until", counted)
    relax = Relax(mode="quickmin", check_every=32, max_steps=2000)
    events = []
    relax.subscribe(events.append)
    res = relax.run(sim)
    chunks = [e for e in events if e.kind == "chunk"]
    assert not loops
    assert len(chunks) == 1 + (res.steps - 1 + 31) // 32  # after the first step, then every 32
    Relax(mode="quickmin", check_every=32, max_steps=2000).run(_grown("cpu", True))
    assert loops  # without a recorder the same relaxation loops on the device


@pytest.mark.cuda
def test_on_cuda_a_relaxation_is_a_replayed_loop_graph():
    """After one uncaptured warm-up chunk per loop, the relaxation's chunks replay one
    captured while-loop graph; a second relaxation replays the same graph."""
    sim = _grown("cuda", True)
    relax = Relax(mode="quickmin", force_ratio=1e-2, overlap=1e-4, check_every=32, max_steps=6000)
    res = relax.run(sim)
    g = sim.graph_counts
    assert res.steps > 10 * relax.check_every
    assert g["uncaptured_steps"] <= 2 * relax.check_every + 64  # the first steps and the warm-up chunk
    assert sim.device_loops  # the capture worked (a failure turns device loops off with a warning)
    sim.set_radii(sim.radii * 1.01)
    relax.run(sim)
    assert sim.graph_counts["uncaptured_steps"] <= g["uncaptured_steps"] + 64


@pytest.mark.parametrize(("value", "on"), [("", False), ("0", False), ("1", True)])
def test_the_environment_switch(value, on, monkeypatch):
    monkeypatch.setenv("WARPGEL_DEVICE_LOOPS", value)
    assert Simulation(random_packing(n=20, phi=0.2), ContactModel(), device="cpu").device_loops is on


def test_a_bad_switch_value_is_refused_by_name(monkeypatch):
    from warpgel.errors import InputError

    monkeypatch.setenv("WARPGEL_FUSE_TERMS", "yes")
    with pytest.raises(InputError, match="WARPGEL_FUSE_TERMS must be 0 or 1"):
        Simulation(random_packing(n=20, phi=0.2), ContactModel(), device="cpu")
