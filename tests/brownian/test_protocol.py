"""BrownianCoagulation: stages, stopping rule, paths (dpH step / ramp, dI), HDF5 layout,
checkpoint/resume, time-step and input validation."""

import math

import h5py
import numpy as np
import pytest

from warpgel.analysis.clusters import bond_clusters as clusters
from warpgel.errors import InputError
from warpgel.placement import random_suspension
from warpgel.protocols import BrownianCoagulation

D0 = 0.5e-6
FAST = dict(device="cpu", equilibration_time=1e-4, check_interval=2e-4, max_time=0.02)


@pytest.fixture(scope="module")
def dph_step():
    proto = BrownianCoagulation(n_particles=300, psi0=0.0, seed=1, **FAST)
    return proto, proto.run()


def test_dph_step_reaches_one_percolating_cluster(dph_step):
    _, res = dph_step
    r = res.results
    assert r["converged"] == 1 and r["percolating"] == 1
    assert np.all(r["wraps"] == 1)
    assert r["largest_cluster_fraction"] >= 1 - 1e-3 and r["unbonded_fraction"] <= 1e-3
    assert r["coagulation_time"] > r["percolation_time"] > 0
    assert 3.0 < r["bonds_per_particle"] < 6.0
    assert r["phi"] == pytest.approx(0.4)
    s = res.series
    assert np.all(np.diff(s["time"]) > 0)
    assert np.all(np.diff(s["largest_cluster"]) >= 0)  # irreversible: clusters only grow
    assert np.all(np.diff(s["bonds_per_particle"]) >= 0)
    assert s["largest_cluster"][-1] == 300
    assert np.all(s["surface_potential"] == 0.0)


def test_interpenetration_within_thesis_bound(dph_step):
    # thesis sec. 5.2: < 0.1% of contacts above 1.0% d0, maximum 1.3% d0
    r = dph_step[1].results
    assert r["interpenetration_max_d0"] < 0.014
    assert r["fraction_above_1pct"] < 0.005
    assert r["interpenetration_mean_d0"] < 0.004


def test_hdf5_layout(dph_step, tmp_path):
    proto, res = dph_step
    path = res.write(tmp_path / "bd.h5")
    with h5py.File(path, "r") as f:
        assert f.attrs["format"] == "warpgel/1"
        for a in ("warpgel_version", "created", "device", "seed"):
            assert a in f.attrs
        st = f["structure"]
        assert st["positions"].shape == (300, 3) and st["positions"].dtype == np.float64
        assert st["radii"].shape == (300,) and np.allclose(st["radii"][()], 0.25e-6)
        assert np.all(st["kind"][()] == 0)
        assert np.allclose(st.attrs["box"], res.structure.box.L) and np.all(st.attrs["periodic"])
        bonds = st["bonds"][()]
        assert bonds.ndim == 2 and bonds.shape[1] == 2 and bonds.dtype == np.int32
        cid = st["cluster_id"][()]
        assert cid.shape == (300,) and np.all(cid == 0)
        ser = f["series"]
        for k in ("time", "bonded_fraction", "coordination", "largest_cluster", "bonds_per_particle"):
            assert ser[k].shape == ser["time"].shape
        assert ser["bonded_fraction"][-1] == 1.0
        res_attrs = f["results"].attrs
        for k in ("converged", "coagulation_time", "dt", "z", "interpenetration_max_d0", "barrier_kT"):
            assert k in res_attrs
        assert "suspension" in f["snapshots"]
        assert "psi0" in f["params"].attrs["json"]
    from warpgel.io import hdf5

    back = hdf5.read(path)
    assert back["structure"].bonds.shape == bonds.shape


def test_dph_ramp_reaches_one_cluster():
    proto = BrownianCoagulation(n_particles=200, psi0=0.0, ramp_time=3e-4, seed=2, **FAST)
    res = proto.run()
    r, s = res.results, res.series
    assert r["converged"] == 1 and r["largest_cluster_fraction"] == 1.0
    psi = s["surface_potential"]
    assert psi[0] == pytest.approx(30e-3) and psi[-1] == 0.0 and np.all(np.diff(psi) <= 0)
    assert proto.value_at(1.5e-4) == pytest.approx(15e-3)


def test_dI_path_reaches_one_cluster():
    proto = BrownianCoagulation(n_particles=200, psi0=12e-3, path="dI", seed=3, **FAST)
    sus = proto.suspension_model()
    assert sus.hamaker == 0 and sus.kappa == pytest.approx(1e8 / 3) and sus.surface_potential == 12e-3
    res = proto.run()
    r = res.results
    assert r["converged"] == 1 and r["percolating"] == 1
    assert np.all(res.series["kappa"] == 1e8)
    assert r["barrier_kT"] < 0.5  # 12 mV: Delta E about 0 kT


def test_dI_ramp_raises_kappa_linearly_to_its_final_value():
    proto = BrownianCoagulation(n_particles=150, psi0=13e-3, path="dI", ramp_time=2e-3, seed=4, **FAST)
    k0 = 1e8 / 3
    assert proto.value_at(0.0) == pytest.approx(k0)
    assert proto.value_at(1e-3) == pytest.approx(0.5 * (k0 + 1e8))
    assert proto.value_at(5e-3) == pytest.approx(1e8)
    res = proto.run()
    t, kappa = res.series["time"], res.series["kappa"]
    assert np.all(np.diff(kappa) >= 0) and kappa[-1] == pytest.approx(1e8)
    # the potential is updated once per chunk (CUDA graph) from the ramp value at the chunk's
    # start; the series records the value in force during the last chunk before each check
    lag = proto.chunk * res.results["dt"]
    during = (t > 0) & (t < 2e-3)
    expect = k0 + (1e8 - k0) * (t[during] - lag) / 2e-3
    assert during.sum() >= 5 and np.allclose(kappa[during], expect, rtol=1e-9)
    assert res.results["converged"] == 1


def test_secondary_tolerance_continues_until_the_well_has_emptied_enough():
    base = dict(n_particles=150, psi0=13e-3, seed=6, **FAST)
    first = BrownianCoagulation(**base).run().results
    assert first["converged"] == 1 and first["secondary_contacts_fraction"] > 0.02
    tol = 0.5 * first["secondary_contacts_fraction"]
    res = BrownianCoagulation(secondary_tolerance=tol, **base).run()
    r = res.results
    assert r["converged"] == 1 and r["secondary_contacts_fraction"] <= tol
    assert r["coagulation_time"] > first["coagulation_time"]  # same trajectory, run on
    assert r["bonds_per_particle"] > first["bonds_per_particle"]  # pairs left the well into bonds


def test_min_time_and_secondary_series():
    proto = BrownianCoagulation(n_particles=150, psi0=12e-3, seed=5, min_time=1.6e-3, **FAST)
    res = proto.run()
    r, s = res.results, res.series
    assert r["converged"] == 1 and r["coagulation_time"] >= 1.6e-3
    assert s["percolating"][-1] == 1 and np.all(s["percolating"][np.argmax(s["percolating"] > 0) :] == 1)
    sec = s["secondary_fraction"]
    assert sec.shape == s["time"].shape and np.all((sec >= 0) & (sec <= 1)) and sec.max() > 0
    assert r["secondary_contacts_fraction"] == pytest.approx(sec[-1])


def test_secondary_fraction_counts_unbonded_pairs_in_the_well():
    import warpgel as wg
    from warpgel.protocols.coagulation import secondary_fraction as _secondary_fraction

    from .helpers import bd_system

    m = wg.DLVO(surface_potential=15e-3)
    r_sec, _ = m.secondary_minimum()
    L = 8 * D0
    x = [[1 * D0, 1 * D0, 1 * D0], [1 * D0 + r_sec, 1 * D0, 1 * D0]]  # unbonded, in the well
    x += [[5 * D0, 5 * D0, 5 * D0], [6 * D0, 5 * D0, 5 * D0], [5 * D0, 6 * D0, 5 * D0]]  # bonded
    x += [[1 * D0, 5 * D0, 1 * D0], [1 * D0, 5 * D0 + 1.3 * D0, 1 * D0]]  # too far apart
    sim, _, _ = bd_system(np.array(x), L, m)
    sim.bond_pairs([[2, 3], [2, 4]])
    assert _secondary_fraction(sim, m) == pytest.approx(1 / 3)
    assert _secondary_fraction(sim, wg.DLVO(surface_potential=0.0)) == 0.0
    with pytest.raises(InputError):
        BrownianCoagulation(secondary_tolerance=1.5).plan()
    with pytest.raises(InputError):
        BrownianCoagulation(min_time=-1.0).plan()


def test_device_shell_count_equals_the_host_search():
    """sim.unbonded_in_shell (candidate rows, on the device) counts the pairs that the host
    search (cKDTree) finds, in a moving random suspension with bonds; None beyond the rows."""
    import warpgel as wg
    from warpgel import placement
    from warpgel.protocols.coagulation.observe import host_unbonded_in_shell

    from .helpers import bd_system

    m = wg.DLVO(surface_potential=15e-3)
    s = placement.random_suspension(400, 0.3, D0, 3)
    sim, _, _ = bd_system(s.positions, s.box.L[0], m, bonding=False)
    sim.run(300)  # rows from the last rebuild, particles moved since
    x = sim.positions
    near = [
        (i, j)
        for i in range(0, 400, 7)
        for j in range(i + 1, 400)
        if np.linalg.norm(sim.box.minimum_image(x[j] - x[i])) < 1.2 * D0
    ]
    sim.bond_pairs(near[::2])
    bonds = sim.bonds()
    assert len(bonds) > 20
    reach = sim.reach
    for lo, hi in [(0.0, 1.05 * D0), (1.01 * D0, 1.2 * D0), (D0, D0 + reach)]:
        n_dev = sim.unbonded_in_shell(lo, hi)
        assert n_dev == host_unbonded_in_shell(sim, bonds, lo, hi) and n_dev > 0
    assert sim.unbonded_in_shell(D0, D0 + 1.01 * reach) is None  # not every such pair is a candidate
    with pytest.raises(InputError):
        sim.unbonded_in_shell(1.2 * D0, D0)


def test_checkpoint_resume_is_bit_identical(tmp_path):
    ck = tmp_path / "ck.h5"
    kw = dict(FAST, max_time=1.2e-3, check_interval=2e-4)
    proto = BrownianCoagulation(n_particles=150, psi0=12e-3, seed=4, checkpoint=str(ck), **kw)
    full = proto.run()
    assert ck.exists() and full.results["converged"] == 0
    with h5py.File(ck, "r") as f:
        done = __import__("json").loads(f["run_state"].attrs["state"])["steps"]
    assert 0 < done < full.results["coagulation_steps"]
    resumed = BrownianCoagulation.resume(ck)
    assert resumed.results["coagulation_steps"] == full.results["coagulation_steps"]
    assert np.array_equal(resumed.structure.positions, full.structure.positions)
    assert np.array_equal(resumed.structure.bonds, full.structure.bonds)
    for k in ("time", "largest_cluster", "bonds_per_particle"):
        assert np.array_equal(resumed.series[k], full.series[k])
    # the cap can be raised on resume
    longer = BrownianCoagulation.resume(ck, max_time=1.6e-3)
    assert longer.results["coagulation_steps"] > full.results["coagulation_steps"]


def test_plan_reports_time_step_rule():
    p = BrownianCoagulation(psi0=15e-3).plan()
    ts = p["time_step"]
    assert ts["rms_step"] <= 0.1 / 1e8 * (1 + 1e-9)
    assert ts["max_drift"] <= 0.1 / 1e8 * (1 + 1e-9)
    assert p["final_potential"]["barrier_kT"] == pytest.approx(5.65, abs=0.01)
    assert p["check_steps"] % p["chunk"] == 0 and p["equilibration_steps"] % p["chunk"] == 0
    assert 0.1 * D0 <= p["skin"] < 0.3 * D0
    assert "RMS step" in p["describe"]


def test_time_step_that_cannot_resolve_kappa_is_rejected():
    ok = BrownianCoagulation(psi0=15e-3).plan()["dt"]
    with pytest.raises(InputError, match="too large for kappa"):
        BrownianCoagulation(psi0=15e-3, dt=4 * ok).plan()
    with pytest.raises(InputError, match="too large for kappa"):
        BrownianCoagulation(psi0=0.0, kappa=1e9, dt=ok).plan()  # fine Debye length, same dt
    assert BrownianCoagulation(psi0=15e-3, dt=0.5 * ok).plan()["dt"] == 0.5 * ok


@pytest.mark.parametrize(
    "kw, msg",
    [
        (dict(phi=0.6), "volume fraction"),
        (dict(phi=0.0), "volume fraction"),
        (dict(phi=-0.1), "volume fraction"),
        (dict(psi0=-1e-3), "surface potential"),
        (dict(psi_initial=-1e-3), "surface potential"),
        (dict(temperature=-10.0), "temperature"),
        (dict(temperature=0.0), "temperature"),
        (dict(kappa=-1e8), "kappa"),
        (dict(path="dX"), "path"),
        (dict(n_particles=1), "particles"),
        (dict(psi0=40e-3), "psi_initial"),
        (dict(path="dI", psi0=0.0), "dI path"),
        (dict(hamaker=-1e-20), "Hamaker"),
        (dict(max_time=0.0), "max_time"),
    ],
)
def test_bad_inputs_are_rejected(kw, msg):
    with pytest.raises(InputError, match=msg):
        BrownianCoagulation(**kw).plan()


def test_from_dict_rejects_unknown_keys_and_accepts_ionic_strength():
    with pytest.raises(InputError, match="unknown"):
        BrownianCoagulation.from_dict({"psi": 1e-3})
    p = BrownianCoagulation.from_dict({"ionic_strength": 1e-3})
    assert p.kappa == pytest.approx(1.03e8, rel=0.01)
    q = BrownianCoagulation.from_dict(p.to_dict())
    assert q.kappa == p.kappa
    with pytest.raises(InputError):
        BrownianCoagulation.from_dict({"ionic_strength": -1.0})


def test_random_suspension_and_clusters():
    s = random_suspension(200, 0.4, D0, seed=0)
    assert s.volume_fraction == pytest.approx(0.4)
    x = s.positions
    d = s.box.minimum_image(x[:, None] - x[None])
    r = np.linalg.norm(d, axis=-1) + np.eye(200) * D0
    assert r.min() >= D0 * (1 - 1e-9)
    assert np.array_equal(random_suspension(200, 0.4, D0, seed=0).positions, x)
    with pytest.raises(InputError):
        random_suspension(200, 0.6, D0)
    lab, sizes, wraps = clusters(4, np.array([[0, 1], [2, 3], [1, 0]]))
    assert list(sizes) == [2, 2] and lab[0] == lab[1] != lab[2]
    assert math.isfinite(sizes.sum())
