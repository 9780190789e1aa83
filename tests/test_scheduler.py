"""Pipelines from TOML: stage registry, recorders, checkpoint manifest, resume, CLI."""

import json

import numpy as np
import pytest

import warpgel as wg
from warpgel import scheduler
from warpgel.cli import main
from warpgel.errors import InputError
from warpgel.io import hdf5

R = 0.25e-6


def write_packing(path, n=60, phi=0.45, seed=0):
    rng = np.random.default_rng(seed)
    L = R * (4 * np.pi * n / (3 * phi)) ** (1 / 3)
    s = wg.Structure(rng.uniform(0, L, (n, 3)), R, wg.Box.cube(L))
    hdf5.write(path, s)
    return s


@pytest.fixture
def counting_stage():
    calls = []

    @scheduler.stage("test_shift")
    def shift(ctx, params, output):
        calls.append(dict(params))
        s = ctx.require_structure("test_shift").copy()
        s.positions = s.box.wrap(s.positions + params.get("dx", 0.0))
        for k in range(params.get("events", 0)):
            ctx.emit("cycle", k, None, {"k": k, "k2": k * k})
        hdf5.write(output, s, results={"calls": len(calls)})
        return scheduler.StageOutput(output, s, {"calls": len(calls)})

    yield calls
    scheduler.STAGES.pop("test_shift", None)


def pipeline_text(inp, extra=""):
    return f"""
[pipeline]
name = "t"
out_dir = "out"
device = "cpu"
seed = 2

[[stage]]
type = "test_shift"
input = "{inp}"
[stage.params]
dx = 1e-8
events = 7
[[stage.recorder]]
type = "series"
every = 3
path = "trace.h5"

[[stage]]
type = "relax"
output = "relaxed.h5"
[stage.params]
kn = 1e3
max_steps = 3000
{extra}

[[stage]]
type = "bond"
[stage.params]
tolerance = 0.01

[[stage]]
type = "analyze"
[stage.params]
methods = "coordination"
"""


def test_pipeline_runs_stages_records_and_resumes(tmp_path, counting_stage):
    write_packing(tmp_path / "start.h5")
    toml = tmp_path / "p.toml"
    toml.write_text(pipeline_text("start.h5"))
    m = scheduler.run_pipeline(toml, progress=False)
    out = tmp_path / "out"
    assert [m["stages"][str(i)]["type"] for i in range(4)] == ["test_shift", "relax", "bond", "analyze"]
    assert len(counting_stage) == 1
    # recorder fired on events 0, 3, 6
    tr = hdf5.read(out / "trace.h5")["series"]
    assert list(tr["k"]) == [0, 3, 6] and list(tr["k2"]) == [0, 9, 36]
    relaxed = hdf5.read(out / "relaxed.h5")
    assert relaxed["results"]["reason"] in ("free", "balanced")
    bonded = hdf5.read(out / "02_bond.h5")
    assert bonded["results"]["n_bonds"] == len(bonded["structure"].bonds) > 0
    rep = json.loads((out / "03_analyze.json").read_text())
    assert "coordination" in json.dumps(rep)
    man = json.loads((out / "pipeline_state.json").read_text())
    assert set(man["stages"]) == {"0", "1", "2", "3"}

    # resume: nothing reruns
    m2 = scheduler.run_pipeline(toml, progress=False)
    assert len(counting_stage) == 1
    assert all(st.get("skipped") for st in m2["stages"].values())

    # a changed stage reruns, the unchanged one before it does not
    toml.write_text(pipeline_text("start.h5", extra="force_ratio = 5e-3"))
    m3 = scheduler.run_pipeline(toml, progress=False)
    assert len(counting_stage) == 1
    assert m3["stages"]["0"].get("skipped") and not m3["stages"]["1"].get("skipped")

    # restart ignores the manifest
    scheduler.run_pipeline(toml, progress=False, resume=False)
    assert len(counting_stage) == 2


def test_interrupted_stage_keeps_finished_ones(tmp_path, counting_stage):
    write_packing(tmp_path / "start.h5")
    toml = tmp_path / "p.toml"
    text = pipeline_text("start.h5").replace('methods = "coordination"', 'methods = "no_such_method"')
    toml.write_text(text)
    with pytest.raises(InputError, match="no_such_method"):
        scheduler.run_pipeline(toml, progress=False)
    man = json.loads((tmp_path / "out" / "pipeline_state.json").read_text())
    assert set(man["stages"]) == {"0", "1", "2"}
    toml.write_text(pipeline_text("start.h5"))
    m = scheduler.run_pipeline(toml, progress=False)
    assert m["stages"]["2"].get("skipped") and not m["stages"]["3"].get("skipped")
    assert len(counting_stage) == 1


@pytest.mark.parametrize(
    "text,match",
    [
        ("[pipeline]\nname='x'\n", "at least one"),
        ("[[stage]]\ntype='nope'\n", "unknown type"),
        ("[[stage]]\ntype='bond'\nbogus=1\n", "unknown key"),
        ("[pipeline]\ncolour='red'\n[[stage]]\ntype='bond'\n", "unknown key"),
        ("[[stage]]\ntype='bond'\n[[stage.recorder]]\ntype='movie'\n", "recorder"),
    ],
)
def test_bad_pipelines(tmp_path, text, match):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(InputError, match=match):
        scheduler.Pipeline.from_toml(p)


def test_stage_without_structure_is_an_input_error(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text("[pipeline]\ndevice='cpu'\n[[stage]]\ntype='bond'\n")
    with pytest.raises(InputError, match="needs a structure"):
        scheduler.run_pipeline(p, progress=False)


def test_registry_names():
    for name in ("vem", "bd", "relax", "bond", "analyze"):
        assert name in scheduler.STAGES
    for name in ("series", "snapshots", "rerun"):
        assert name in scheduler.RECORDERS


def test_cli_run_vem_pipeline_and_resume(tmp_path, capsys):
    toml = tmp_path / "vem.toml"
    toml.write_text(
        """
[pipeline]
out_dir = "o"
seed = 4
[[stage]]
type = "vem"
output = "v.h5"
[stage.params]
ns = 60
n = 0.5
r_v0 = 1.25e-8
q_max = 0.3
[[stage.recorder]]
type = "snapshots"
every = 2
[[stage]]
type = "analyze"
[stage.params]
methods = "coordination"
"""
    )
    assert main(["run", str(toml), "--device", "cpu", "--no-progress"]) == 0
    d = hdf5.read(tmp_path / "o" / "v.h5")
    assert d["structure"].n == 60 and d["params"]["seed"] == 4
    snaps = hdf5.read(tmp_path / "o" / "00_vem_snapshots.h5")["snapshots"]
    assert len(snaps) >= 3
    assert main(["run", str(toml), "--device", "cpu", "--no-progress"]) == 0
    assert "skipped" in capsys.readouterr().out
    assert main(["run", str(tmp_path / "missing.toml"), "--device", "cpu"]) == 2


def test_bd_stage_runs_the_brownian_protocol(tmp_path):
    """The registered "bd" stage drives BrownianCoagulation and hands its gel to analyze."""
    text = """
[pipeline]
name = "bd-small"
out_dir = "out"
device = "cpu"
seed = 2

[[stage]]
type = "bd"
output = "bd.h5"
[stage.params]
n = 150
phi = 0.4
psi0 = 0.0

[[stage]]
type = "analyze"
output = "report.json"
[stage.params]
methods = "coordination,clusters"
"""
    p = tmp_path / "p.toml"
    p.write_text(text)
    assert main(["run", str(p), "--no-progress"]) == 0
    run = hdf5.read(tmp_path / "out" / "bd.h5")
    s = run["structure"]
    assert s.n == 150 and len(s.bonds) > s.n  # a bonded gel (z > 2)
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["clusters"]["percolating"] is True or any(rep["clusters"]["percolating"])
    assert rep["coordination"]["mean"] > 2.0


def test_vem_stage_killed_mid_growth_resumes_from_its_checkpoint(tmp_path, monkeypatch):
    """A vem stage interrupted during growth leaves <output>.ckpt.h5; the next `run` resumes
    it (same stage parameters) instead of starting over, and removes it when done."""
    from warpgel.errors import RunPaused
    from warpgel.protocols import VoidExpansion

    toml = tmp_path / "p.toml"
    toml.write_text(
        '[pipeline]\nout_dir = "o"\nseed = 4\n[[stage]]\ntype = "vem"\noutput = "v.h5"\n'
        "[stage.params]\nns = 60\nn = 0.5\nr_v0 = 1.25e-8\nq_max = 0.3\n"
    )
    ck = tmp_path / "o" / "v.ckpt.h5"
    kw = dict(ns=60, n=0.5, r_v0=1.25e-8, q_max=0.3, device="cpu", seed=4)
    with pytest.raises(RunPaused):  # the "killed" first attempt
        VoidExpansion(**kw, checkpoint=str(ck)).run(wall_limit_s=0.0)
    calls = []
    real = VoidExpansion.resume.__func__
    spy = classmethod(lambda c, *a, **k: calls.append(1) or real(c, *a, **k))
    monkeypatch.setattr(VoidExpansion, "resume", spy)
    assert main(["run", str(toml), "--device", "cpu", "--no-progress"]) == 0
    assert calls == [1] and not ck.exists()
    ref = VoidExpansion(**kw).run()
    d = hdf5.read(tmp_path / "o" / "v.h5")
    assert np.array_equal(d["structure"].positions, ref.structure.positions)
