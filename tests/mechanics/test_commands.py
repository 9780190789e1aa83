"""`warpgel shear` / `warpgel compress` and the pipeline stages: results, bad input (one line,
exit 2, no output file), resume, --rerun."""

import numpy as np
import pytest

import warpgel as wg
from warpgel.cli import main
from warpgel.io import hdf5
from warpgel.structure import VOID

from .helpers import A_FCC, bonded_fcc

FAST = ["--cycles", "2", "--steps-per-cycle", "400", "--samples-per-cycle", "8", "--spheres", "1"]
FAST += ["--device", "cpu", "--no-progress"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    fcc = bonded_fcc(3, 3, 5)
    hdf5.write(d / "fcc.h5", fcc)
    hdf5.write(d / "nobonds.h5", wg.Structure(fcc.positions, fcc.radii, fcc.box))
    x = np.vstack([fcc.positions, 0.5 * fcc.box.L])
    voided = wg.Structure(x, np.r_[fcc.radii, 1e-8], fcc.box, np.r_[fcc.kind, VOID], fcc.bonds)
    hdf5.write(d / "voids.h5", voided)
    return d


def test_shear_command_writes_the_moduli(files, tmp_path, capsys):
    out = tmp_path / "shear.h5"
    assert main(["shear", str(files / "fcc.h5"), "-o", str(out), "--ks", "0", *FAST]) == 0
    assert "G'p =" in capsys.readouterr().out
    d = hdf5.read(out)
    assert d["params"]["ks"] == 0.0 and d["params"]["input"] == str(files / "fcc.h5")
    # the central-spring lattice: C44 = (kn / 2) / a; 400 steps per cycle leave ~2 % of inertia
    assert d["results"]["G_prime_plateau_sample"] == pytest.approx(50 / A_FCC, rel=0.05)
    assert d["series"]["G_prime"].shape == (2,)


@pytest.mark.parametrize(
    "name, extra, words",
    [
        ("nobonds.h5", [], "no bonds"),
        ("fcc.h5", ["--max-strain", "1.5"], "above 100 %"),
        ("fcc.h5", ["--steps-per-cycle", "0"], "steps_per_cycle"),
        ("fcc.h5", ["--steps-per-cycle", "-5"], "steps_per_cycle"),
        ("fcc.h5", ["--layers", "5"], "too thin"),
        ("voids.h5", [], "void particles left"),
    ],
)
def test_bad_shear_input_is_one_line_exit_2_and_leaves_nothing(files, tmp_path, capsys, name, extra, words):
    out = tmp_path / "bad.h5"
    ck = tmp_path / "bad.ckpt.h5"
    argv = ["shear", str(files / name), "-o", str(out), "--checkpoint", str(ck), *FAST, *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err and err.startswith("warpgel: error:")
    assert not out.exists() and not ck.exists()


def test_compress_command_and_bad_lateral(files, tmp_path, capsys):
    out = tmp_path / "compress.h5"
    argv = ["compress", str(files / "fcc.h5"), "-o", str(out), "--ks", "0", "--max-strain", "1e-3"]
    argv += ["--steps", "2000", "--samples", "20", "--device", "cpu", "--no-progress"]
    assert main(argv) == 0
    d = hdf5.read(out)
    assert d["results"]["lateral"] == "fixed"
    assert d["results"]["modulus"] == pytest.approx(100 / A_FCC, rel=0.03)  # C11 = 2 (kn / 2) / a
    assert {"stress_zz", "strain_zz", "broken_bonds"} <= set(d["series"])
    assert main([*argv[:3], str(tmp_path / "bad.h5"), "--lateral", "sideways"]) == 2
    assert "lateral" in capsys.readouterr().err and not (tmp_path / "bad.h5").exists()


def test_shear_command_pauses_and_resumes(files, tmp_path):
    out, ck = tmp_path / "shear.h5", tmp_path / "shear.ckpt.h5"
    argv = ["shear", str(files / "fcc.h5"), "-o", str(out), "--checkpoint", str(ck), *FAST]
    assert main([*argv, "--wall-limit", "0"]) == 3 and ck.exists() and not out.exists()
    assert main(["shear", "--resume", str(ck), "-o", str(out), "--no-progress"]) == 0
    full = tmp_path / "full.h5"
    assert main(["shear", str(files / "fcc.h5"), "-o", str(full), *FAST]) == 0
    np.testing.assert_array_equal(
        hdf5.read(out)["series"]["stress_xz"], hdf5.read(full)["series"]["stress_xz"]
    )


def test_shear_command_records_for_rerun(files, tmp_path):
    pytest.importorskip("rerun")
    rrd = tmp_path / "shear.rrd"
    argv = ["shear", str(files / "fcc.h5"), "-o", str(tmp_path / "s.h5"), "--rerun", str(rrd), *FAST]
    assert main(argv) == 0
    assert rrd.exists() and rrd.stat().st_size > 0


def test_pipeline_shear_and_compress_stages(files, tmp_path):
    from warpgel.pipeline import Pipeline

    cfg = {
        "pipeline": {"device": "cpu", "out_dir": str(tmp_path / "run")},
        "stage": [
            {
                "type": "shear",
                "input": str(files / "fcc.h5"),
                "params": {"cycles": 2, "steps_per_cycle": 400, "samples_per_cycle": 8, "spheres": 1},
                "recorder": [{"type": "series", "path": "osc.h5"}],
            },
            {"type": "compress", "params": {"max_strain": 1e-3, "steps": 400, "samples": 8}},
        ],
    }
    manifest = Pipeline(cfg, base=tmp_path).run(progress=False)
    shear = hdf5.read(manifest["stages"]["0"]["output"])
    assert shear["params"]["input"] == str(files / "fcc.h5")
    assert np.isfinite(shear["results"]["G_prime_plateau"])
    assert hdf5.read(tmp_path / "run" / "osc.h5")["series"]["G_prime"].shape == (2,)  # per oscillation
    comp = hdf5.read(manifest["stages"]["1"]["output"])
    assert comp["params"]["input"] == manifest["stages"]["0"]["output"]  # the sample as sheared
    assert comp["results"]["lateral"] == "fixed"
    bad = {**cfg, "stage": [{"type": "shear", "params": {"cycles": 0}}]}
    with pytest.raises(wg.errors.InputError, match="cycles"):
        Pipeline(bad, base=tmp_path)
