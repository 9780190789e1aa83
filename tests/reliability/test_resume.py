"""Issue 13's two pipeline scenarios, through `warpgel run` exactly as reported:

- after a full run, stage 0's `ns` changes: stage 0 reruns and so do `bond` and `analyze`
  (they used to print "skipped (done)" and keep the old particles);
- a run killed at growth cycle 51 of a 70-row VEM stage (cycles 0..69, checkpoints every 10)
  resumes from cycle 50 and its series recorder has all 70 rows (it used to have 9).
"""

from __future__ import annotations

import json

import numpy as np

from warpgel import pipeline as pl
from warpgel.cli import main
from warpgel.io import hdf5

PIPE = """
[pipeline]
out_dir = "o"
device = "cpu"
seed = 4
[[stage]]
type = "vem"
output = "v.h5"
[stage.params]
ns = {ns}
n = 0.5
r_v0 = {r_v0}
q_max = 0.35
[[stage.recorder]]
type = "series"
path = "trace.h5"
{extra}
[[stage]]
type = "bond"
[stage.params]
eps = 0.01
[[stage]]
type = "analyze"
[stage.params]
methods = "coordination"
"""


def _run(toml, capsys) -> tuple[int, str]:
    rc = main(["run", str(toml), "--no-progress"])
    return rc, capsys.readouterr().out


def test_a_new_ns_for_stage_0_reruns_bond_and_analyze(tmp_path, capsys):
    toml = tmp_path / "p.toml"
    toml.write_text(PIPE.format(ns=60, r_v0=1.25e-8, extra=""))
    assert _run(toml, capsys)[0] == 0
    rc, out = _run(toml, capsys)
    assert rc == 0 and out.count("skipped (done)") == 3  # nothing changed: all three skipped
    toml.write_text(PIPE.format(ns=64, r_v0=1.25e-8, extra=""))
    rc, out = _run(toml, capsys)
    assert rc == 0 and "skipped" not in out, out
    assert hdf5.read_structure(tmp_path / "o" / "01_bond.h5").n == 64
    report = json.loads((tmp_path / "o" / "02_analyze.json").read_text())
    assert report["meta"]["n_particles"] == 64


class _KillAt51(pl.SeriesRecorder):
    """Raises KeyboardInterrupt (a killed `warpgel run`) at growth cycle 51, once."""

    armed = True

    def on_cycle(self, event):
        if _KillAt51.armed and event.index == 51:
            _KillAt51.armed = False
            raise KeyboardInterrupt


def test_a_run_killed_at_cycle_51_keeps_all_70_series_rows(tmp_path, capsys):
    pl.RECORDERS["kill51"] = _KillAt51
    try:
        ref, run = tmp_path / "ref", tmp_path / "run"
        ref.mkdir()
        run.mkdir()
        (ref / "p.toml").write_text(PIPE.format(ns=60, r_v0=1.25e-9, extra=""))
        assert _run(ref / "p.toml", capsys)[0] == 0
        cycles = hdf5.read(ref / "o" / "v.h5")["results"]["cycles"]
        assert cycles == 69  # 70 rows: cycles 0 .. 69 (the run)
        kill = '[[stage.recorder]]\ntype = "kill51"\npath = "kill.h5"\n'
        (run / "p.toml").write_text(PIPE.format(ns=60, r_v0=1.25e-9, extra=kill))
        assert _run(run / "p.toml", capsys)[0] == 130  # interrupted
        assert (run / "o" / "v.ckpt.h5").exists() and not (run / "o" / "trace.h5").exists()
        assert _run(run / "p.toml", capsys)[0] == 0
        got = hdf5.read(run / "o" / "trace.h5")["series"]
        want = hdf5.read(ref / "o" / "trace.h5")["series"]
        assert list(got["event_index"]) == list(range(70))
        for k in want:
            assert np.array_equal(got[k], want[k]), k  # every row as in the uninterrupted run
        a, b = hdf5.read_structure(run / "o" / "v.h5"), hdf5.read_structure(ref / "o" / "v.h5")
        assert np.array_equal(a.positions, b.positions)  # resume stays bit-identical
    finally:
        pl.RECORDERS.pop("kill51", None)
        _KillAt51.armed = True
