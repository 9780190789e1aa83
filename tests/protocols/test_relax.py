"""Relaxation stop rules and the on-device observable reduction (warpgel.protocols.relax)."""

import numpy as np
import pytest

import warpgel as wg
from warpgel.engine import ContactModel, DampedLeapfrog, Descent, QuickMin, Simulation
from warpgel.errors import InputError
from warpgel.protocols.relax import Relax, measure, restore

R = 0.25e-6


def packing(n=120, phi=0.3, seed=0, voids=0):
    rng = np.random.default_rng(seed)
    L = R * (4 * np.pi * n / (3 * phi)) ** (1 / 3)
    kind = np.zeros(n, dtype=np.int8)
    kind[n - voids :] = 1
    return wg.Structure(rng.uniform(0, L, (n, 3)), R, wg.Box.cube(L), kind)


def make_sim(s, device="cpu", **kw):
    model = ContactModel(kn={0: 1e3, 1: 1e2}, ks=1e-2, density=3690.0, friction=0.0, damping=0.7)
    return Simulation(s, model, device=device, **kw)


def test_measure_matches_host_observables(device):
    sim = make_sim(packing(phi=0.5), device=device)
    sim.run(3)
    st = measure(sim)
    c = sim.contacts()
    touching = (c["overlap"] > 0) | c["bonded"]
    assert st.strain_energy == pytest.approx(sim.strain_energy(), rel=1e-9)
    assert st.max_overlap == pytest.approx(c["overlap"].max(), rel=1e-9)
    assert st.mean_overlap == pytest.approx(c["overlap"][touching].mean(), rel=1e-9)
    assert st.contacts_per_particle == pytest.approx(2 * touching.sum() / sim.n)
    ke = sum(sim.kinetic_energy())
    assert st.kinetic_energy == pytest.approx(ke, rel=1e-9)
    assert st.force_ratio_all == pytest.approx(sim.unbalanced_force_ratio(), rel=1e-9)


def test_kind_filter_counts_only_those_particles():
    sim = make_sim(packing(phi=0.5, voids=40))
    sim.run(2)
    assert measure(sim, kinds=(0,)).n == 80
    assert measure(sim, kinds=(1,)).n == 40
    assert measure(sim).n == 120


@pytest.mark.parametrize("mode", ["quickmin", "descent"])
def test_minimisers_resolve_overlaps_below_jamming(mode):
    sim = make_sim(packing(phi=0.3, seed=2))
    assert measure(sim).n == 120
    res = Relax(mode=mode, overlap=1e-4, max_steps=20_000, check_every=64).run(sim)
    assert res.reason == "free", res
    assert res.state.max_overlap <= 1e-4 * R
    c = sim.contacts()
    assert c["overlap"].size == 0 or c["overlap"].max() <= 1e-4 * R * 1.01
    integ = QuickMin if mode == "quickmin" else Descent
    assert type(sim.integrator) is integ
    restore(sim)
    assert type(sim.integrator) is DampedLeapfrog


def test_quickmin_is_faster_than_descent_and_stops_free_flight():
    steps = {}
    for mode in ("quickmin", "descent"):
        sim = make_sim(packing(phi=0.35, seed=4))
        steps[mode] = Relax(mode=mode, overlap=1e-4, max_steps=40_000, check_every=32).run(sim).steps
    assert steps["quickmin"] < steps["descent"]
    # a lone particle in free flight stops at the first quick-min step
    s = wg.Structure(np.array([[1e-6, 1e-6, 1e-6]]), R, wg.Box.cube(4e-6))
    sim = make_sim(s)
    sim.velocities = np.array([[1e-3, 0, 0]])
    Relax(steps=2).run(sim)
    assert np.all(sim.velocities == 0)


def test_jammed_packing_ends_balanced():
    sim = make_sim(packing(n=150, phi=0.75, seed=1))
    res = Relax(mode="quickmin", force_ratio=1e-2, overlap=1e-4, max_steps=40_000).run(sim)
    assert res.reason == "balanced", res
    assert res.state.force_ratio <= 1e-2
    assert res.state.strain_energy > 0  # jammed: stress remains


def test_damped_mode_keeps_engine_integrator_and_cap_is_reported():
    sim = make_sim(packing(phi=0.3, seed=3))
    before = sim.integrator
    res = Relax(mode="damped", overlap=1e-12, kinetic=1e-12, max_steps=64).run(sim)
    assert sim.integrator is before and type(before) is DampedLeapfrog
    assert res.hit_cap and res.reason == "cap" and res.steps == 64


def test_callback_and_fixed_steps():
    sim = make_sim(packing(phi=0.3))
    seen = []
    Relax(overlap=1e-4, check_every=16, max_steps=200).run(sim, callback=seen.append)
    assert seen and all(s.n == 120 for s in seen)
    r = Relax(steps=10).run(sim)
    assert r.reason == "steps" and r.steps == 10


@pytest.mark.parametrize(
    "kw",
    [
        {"mode": "fire"},
        {"force_ratio": 0.0},
        {"overlap": -1.0},
        {"kinetic": float("nan")},
        {"max_steps": 0},
        {"force_ratio": None, "overlap": None},
    ],
)
def test_bad_relax_options(kw):
    with pytest.raises(InputError):
        Relax(**kw)


def test_from_dict_rejects_unknown_keys():
    assert Relax.from_dict({"mode": "descent"}).mode == "descent"
    with pytest.raises(InputError, match="unknown relax option"):
        Relax.from_dict({"tolerance": 1})


def test_relax_reference_stiffness_is_read_in_id_order_after_a_resort():
    """kn of the measured kinds is taken by id: a re-sorted simulation gives the same k_ref."""
    import warpgel as wg
    from warpgel.engine import ContactModel, Simulation
    from warpgel.protocols.relax import Relax

    rng = np.random.default_rng(3)
    n = 64
    kind = (np.arange(n) % 2).astype(np.int8)  # kind 1 (stiff) at odd ids
    L = 12 * 0.25e-6
    s = wg.Structure(rng.uniform(0, L, (n, 3)), 0.25e-6, wg.Box.cube(L), kind=kind)
    model = ContactModel(kn={0: 10.0, 1: 1e3}, density={0: 3690.0, 1: 3690.0})
    plain, moved = Simulation(s, model, device="cpu"), Simulation(s, model, device="cpu")
    from warpgel.engine.resort import reorder

    reorder(moved, np.roll(np.arange(n), 1))  # id 0 stored at 1, ...: kinds swap places
    assert moved.state.perm is not None
    r = Relax(mode="quickmin", kinds=(0,))
    assert r._scales(moved) == r._scales(plain)
    assert r._scales(plain)[1] == 10.0  # the soft kind's kn, not the stiff one's
