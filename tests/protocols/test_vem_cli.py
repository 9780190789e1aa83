"""`warpgel generate vem`: options, --config, bad input as one-line errors (exit code 2)."""

import pytest

from warpgel.cli import main
from warpgel.io import hdf5

TINY = ["--ns", "60", "--n", "0.5", "--r-v0", "1.25e-8", "--q-max", "0.2", "--device", "cpu", "--no-progress"]


@pytest.mark.parametrize(
    "args,match",
    [
        (["--phi", "0.62"], "jamming"),
        (["--phi", "0.65"], "jamming"),
        (["--nv", "0"], "nv"),
        (["--r-s=-1e-7"], "r_s"),
        (["--r-v0", "0"], "r_v0"),
        (["--kn-s", "0"], "kn_s"),
        (["--ks-s=-1"], "ks_s"),
        (["--kn-v", "0"], "kn_v"),
        (["--ks-v", "0"], "ks_v"),
        (["--relax-mode", "fire"], "mode"),
    ],
)
def test_bad_input_one_line_exit_2(tmp_path, capsys, args, match):
    rc = main(["generate", "vem", "--ns", "100", "--device", "cpu", "-o", str(tmp_path / "x.h5"), *args])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and err.startswith("warpgel: error:") and match in err
    assert not (tmp_path / "x.h5").exists()


def test_config_file_and_option_override(tmp_path, capsys):
    cfg = tmp_path / "vem.toml"
    cfg.write_text("ns = 60\nphi = 0.35\nkn_v = 50.0\nseed = 3\n[relax]\nforce_ratio = 5e-3\n")
    out = tmp_path / "v.h5"
    rc = main(["generate", "vem", "--config", str(cfg), "--phi", "0.4", "-o", str(out), *TINY[2:]])
    assert rc == 0
    p = hdf5.read(out)["params"]
    assert p["ns"] == 60 and p["phi"] == 0.4 and p["kn_v"] == 50.0 and p["seed"] == 3
    assert p["relax"]["force_ratio"] == 5e-3
    assert "q_i" in capsys.readouterr().out


def test_unknown_config_key(tmp_path, capsys):
    cfg = tmp_path / "vem.toml"
    cfg.write_text("ns = 60\ncolour = 'red'\n")
    assert main(["generate", "vem", "--config", str(cfg), "-o", str(tmp_path / "x.h5")]) == 2
    assert "colour" in capsys.readouterr().err


def test_every_protocol_parameter_has_an_option_or_a_config_key(tmp_path):
    import inspect

    from warpgel.commands.vem import OPTIONS, load_config
    from warpgel.protocols import VoidExpansion

    names = set(inspect.signature(VoidExpansion.__init__).parameters) - {"self"}
    options = {d for _, d, _, _ in OPTIONS}
    thesis = {"ns", "nv", "n", "phi", "r_s", "r_v0", "blowup_steps", "kn_s", "ks_s", "kn_v", "ks_v"}
    thesis |= {"rho_s", "rho_v", "damping", "friction", "eps", "z_target"}
    assert thesis <= options <= names
    cfg = tmp_path / "all.toml"
    cfg.write_text("\n".join(f"{k} = 1" for k in sorted(names)))
    assert set(load_config(cfg)) == names  # every parameter is a valid config key


def test_relax_mode_thesis_and_fixed_steps_options():
    from warpgel.cli import build_parser
    from warpgel.commands.vem import build

    parser = build_parser()
    args = parser.parse_args(["generate", "vem", "--ns", "60", "--relax-mode", "thesis", "--device", "cpu"])
    vem = build(args)
    assert vem.relax.mode == "damped" and vem.relax.steps == 8000
    fixed = ["--relax-mode", "damped", "--relax-steps", "30"]
    args = parser.parse_args(["generate", "vem", "--ns", "60", *fixed])
    vem = build(args)
    assert vem.relax.mode == "damped" and vem.relax.steps == 30


def test_config_relax_thesis_string(tmp_path):
    from warpgel.cli import build_parser
    from warpgel.commands.vem import build

    cfg = tmp_path / "vem.toml"
    cfg.write_text('ns = 60\nrelax = "thesis"\n')
    vem = build(build_parser().parse_args(["generate", "vem", "--config", str(cfg), "--device", "cpu"]))
    assert vem.relax.mode == "damped" and vem.relax.steps == 8000


def test_wall_limit_pauses_with_exit_3_and_resume_finishes(tmp_path, capsys):
    ck, out, ref = tmp_path / "ck.h5", tmp_path / "v.h5", tmp_path / "ref.h5"
    assert main(["generate", "vem", *TINY, "-o", str(ref)]) == 0
    args = ["generate", "vem", *TINY, "--checkpoint", str(ck), "--wall-limit", "0", "-o", str(out)]
    assert main(args) == 3
    assert "paused" in capsys.readouterr().out and ck.exists() and not out.exists()
    assert main(["generate", "vem", "--resume", str(ck), "--no-progress", "-o", str(out)]) == 0
    a, b = hdf5.read(out), hdf5.read(ref)
    assert a["results"]["cycles"] == b["results"]["cycles"]
    assert (a["structure"].positions == b["structure"].positions).all()
    assert main(["generate", "vem", "--resume", str(tmp_path / "none.h5"), "-o", str(out)]) == 2
