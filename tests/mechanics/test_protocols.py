"""OscillatoryShear and UniaxialCompression on the protocol skeleton: the lattice moduli through
the protocols, the same numbers as the drivers, events, checkpoint / pause / resume,
preparation of a bond-free text input, voids."""

import math

import numpy as np
import pytest

import warpgel as wg
from warpgel.engine import ContactModel, Simulation
from warpgel.errors import InputError, RunPaused
from warpgel.io import hdf5
from warpgel.mechanics import build_rheometer, oscillatory_shear
from warpgel.pipeline.recorders import SeriesRecorder
from warpgel.protocols import OscillatoryShear, UniaxialCompression
from warpgel.structure import VOID

from .helpers import A_FCC, bonded_fcc

KN = 100.0
SHEAR = {"cycles": 2, "steps_per_cycle": 1000, "samples_per_cycle": 16, "spheres": 1, "device": "cpu"}


@pytest.fixture(scope="module")
def lattice(tmp_path_factory):
    path = tmp_path_factory.mktemp("lattice") / "fcc.h5"
    hdf5.write(path, bonded_fcc(3, 3, 5))
    return path


def test_shear_protocol_gives_the_driver_numbers_and_the_lattice_modulus(lattice, tmp_path):
    proto = OscillatoryShear(input=str(lattice), kn=KN, ks=0.0, **SHEAR)
    events = []
    proto.subscribe(events.append)
    res = proto.run()
    # the driver on the same rheometer: the protocol adds nothing to the physics
    rh = build_rheometer(bonded_fcc(3, 3, 5))
    sim = Simulation(rh.structure, rh.model_for(ContactModel(kn=KN, ks=0.0, damping=0.9)), device="cpu")
    kw = {k: v for k, v in SHEAR.items() if k != "device"}
    direct = oscillatory_shear(sim, rh, **kw)
    for name in ("G_prime_plateau", "G_prime_plateau_plate", "G_prime_plateau_sample", "phase_angle"):
        assert res.results[name] == direct.results[name], name
    np.testing.assert_array_equal(res.series["stress_xz"], direct.series["stress_xz"])
    # central springs: C44 = Kn / a with the pair stiffness Kn = kn / 2 (docs/mechanics.md)
    assert res.results["G_prime_plateau_sample"] == pytest.approx(KN / 2 / A_FCC, rel=0.03)
    # events: one chunk per sample, one cycle per oscillation with its G'
    kinds = [e.kind for e in events]
    assert kinds.count("chunk") == 2 * 16 and kinds.count("cycle") == 2
    cycles = [e for e in events if e.kind == "cycle"]
    assert [e.values["oscillation"] for e in cycles] == [1, 2]
    np.testing.assert_allclose([e.values["G_prime"] for e in cycles], res.series["G_prime"], rtol=1e-12)
    assert kinds[0] == "start" and kinds[-1] == "end"


def test_shear_result_file_has_the_issue_names(lattice, tmp_path):
    res = OscillatoryShear(input=str(lattice), kn=KN, **SHEAR).run()
    d = hdf5.read(res.write(tmp_path / "shear.h5"))
    for k in ("G_prime", "G_double_prime", "phase_angle", "G_prime_plateau", "density_scaling"):
        assert np.isfinite(d["results"][k]), k
    for k in ("G_prime", "G_double_prime", "strain_amplitude"):
        assert d["series"][k].shape == (2,), k
    for k in ("stress_xz", "strain_xz", "time"):
        assert d["series"][k].shape == (32,), k
    assert d["params"]["frequency"] == 1.0 and d["params"]["kn"] == KN
    assert d["params"]["input"] == str(lattice) and d["params"]["ks"] == KN / 10  # ks = kn / 10
    # /structure: the sample as tested (periodic, bonded); the rheometer at the end in a snapshot
    s = d["structure"]
    assert s.n == 180 and all(s.box.periodic) and len(s.bonds) == 180 * 6
    assert d["snapshots"]["final"]["positions"].shape == (324, 3)
    # the default amplitude: a plate deflection of 0.1 % of L_box, u_max = 1e-3 Lz, over h
    lz = 5 * A_FCC
    assert d["results"]["max_strain"] == pytest.approx(1e-3 * lz / d["results"]["h"], rel=1e-12)


def test_compression_protocol_constrained_modulus(lattice):
    res = UniaxialCompression(
        input=str(lattice), kn=KN, ks=0.0, max_strain=1e-3, steps=4000, samples=50, device="cpu"
    ).run()
    # box held: C11 = 2 Kn / a of central pair springs Kn = kn / 2
    assert res.results["modulus"] == pytest.approx(2 * KN / 2 / A_FCC, rel=0.03)
    assert res.results["lateral"] == "fixed" and math.isnan(res.results["yield_strain"])
    for k in ("stress_zz", "strain_zz", "broken_bonds"):
        assert res.series[k].shape == (51,), k
    assert "yield_strength" in res.results


def _paused_then_resumed(cls, kw, tmp_path):
    ck = tmp_path / f"{cls.name}.ckpt.h5"
    whole = cls(**kw).run()
    rec = SeriesRecorder()
    proto = cls(**kw, checkpoint=str(ck), checkpoint_every=1000)
    proto.subscribe(rec)
    with pytest.raises(RunPaused):
        proto.run(wall_limit_s=0.0)  # pauses after the first cycle, checkpoint written
    rec2 = SeriesRecorder()
    resumed = cls.resume(ck, recorders=[rec2])
    assert len(rec.rows) == 1  # paused after the first cycle
    return whole, resumed, rec2


def test_shear_pauses_and_resumes_bit_identically(lattice, tmp_path):
    kw = {"input": str(lattice), "kn": KN, **SHEAR}
    whole, resumed, rec = _paused_then_resumed(OscillatoryShear, kw, tmp_path)
    for name in ("stress_xz", "stress_xz_plate", "stress_xz_sample", "strain_xz", "G_prime"):
        np.testing.assert_array_equal(resumed.series[name], whole.series[name], err_msg=name)
    assert resumed.results["G_prime_plateau"] == whole.results["G_prime_plateau"]
    assert [r["oscillation"] for r in rec.rows] == [1, 2]  # the recorder kept its first row


def test_free_compression_pauses_and_resumes_bit_identically(lattice, tmp_path):
    # lateral "free" replaces the simulation at every sample: the checkpoint follows it
    kw = {"input": str(lattice), "kn": KN, "max_strain": 1e-3, "steps": 400, "samples": 8}
    kw.update(lateral="free", device="cpu")
    whole, resumed, rec = _paused_then_resumed(UniaxialCompression, kw, tmp_path)
    for name in ("stress_zz", "stress_xx", "lateral_strain_x", "broken_bonds"):
        np.testing.assert_array_equal(resumed.series[name], whole.series[name], err_msg=name)
    assert len(rec.rows) == 8


def test_preparation_bonds_a_text_input_and_deletes_voids(tmp_path):
    from warpgel.io import text

    fcc = bonded_fcc(3, 3, 5)
    path = tmp_path / "fcc.xyz"
    text.write(path, fcc)
    box = list(fcc.box.lengths)
    with pytest.raises(InputError, match="no bonds"):
        OscillatoryShear(input=str(path), box=box, diameter=2 * fcc.radii[0], **SHEAR).run()
    res = OscillatoryShear(input=str(path), box=box, diameter=2 * fcc.radii[0], prepare=True, **SHEAR).run()
    # every nearest-neighbour pair bonded within eps: 6 bonds per FCC site
    assert res.results["prepared"] == 1 and res.results["n_bonds"] == 6 * fcc.n
    assert res.results["G_prime_plateau_sample"] == pytest.approx((KN / 2 + KN / 20) / A_FCC, rel=0.03)
    # a void in the middle of the box: refused without preparation, deleted (with a warning) with it
    x = np.vstack([fcc.positions, 0.5 * fcc.box.L])
    kind = np.r_[fcc.kind, VOID]
    voided = wg.Structure(x, np.r_[fcc.radii, 0.1 * fcc.radii[0]], fcc.box, kind, fcc.bonds)
    with pytest.raises(InputError, match="1 void particles left"):
        OscillatoryShear(**SHEAR).run(structure=voided)
    with pytest.warns(UserWarning, match="1 void particles deleted"):
        res = OscillatoryShear(prepare=True, **SHEAR).run(structure=voided)
    assert res.results["voids_deleted"] == 1 and res.structure.n == fcc.n


def test_group_velocity_is_set_on_the_device_and_keeps_the_step_context():
    s = bonded_fcc(2, 2, 2)
    sim = Simulation(s, ContactModel(kn=KN), device="cpu")
    sim.velocities = np.full((s.n, 3), 7.0)
    ctx = sim.ctx
    sim.set_group_velocity([1, 3], (1.0, -2.0, 0.5))
    v = sim.velocities
    np.testing.assert_array_equal(v[[1, 3]], [[1.0, -2.0, 0.5]] * 2)
    np.testing.assert_array_equal(np.delete(v, [1, 3], axis=0), 7.0)
    assert sim.ctx is ctx  # nothing invalidated: captured graphs stay valid
    with pytest.raises(InputError, match="particle ids"):
        sim.set_group_velocity([s.n], (0.0, 0.0, 0.0))


@pytest.mark.cuda
def test_shear_on_cuda_with_graphs_matches_the_cpu(lattice):
    # gather kernels and fixed-order reductions: CUDA (graphs replayed between samples, the plate
    # velocity written on the device) gives the CPU numbers up to float64 rounding
    kw = {"input": str(lattice), "kn": KN, **SHEAR, "steps_per_cycle": 2048}
    cpu = OscillatoryShear(**kw).run()
    gpu = OscillatoryShear(**{**kw, "device": "cuda"}).run()
    for name in ("G_prime_plateau", "G_prime_plateau_plate", "G_prime_plateau_sample"):
        assert gpu.results[name] == pytest.approx(cpu.results[name], rel=1e-9), name
    np.testing.assert_allclose(gpu.series["strain_xz"], cpu.series["strain_xz"], rtol=1e-12)
