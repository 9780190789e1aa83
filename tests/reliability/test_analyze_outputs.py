"""`warpgel analyze` outputs: the --rerun recording (read back), and all-or-nothing writing
(no partial report set when a later output fails)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import warpgel as wg
from warpgel.cli import main
from warpgel.io import hdf5

from ..viz.helpers import frames, read_rrd

D = 5e-7  # particle diameter [m]


def _row_with_voids() -> wg.Structure:
    """6 touching spheres in a straight row (bonded) plus 2 void particles far away."""
    x = [[(2 + k) * D, 5 * D, 5 * D] for k in range(6)] + [[15 * D, 15 * D, 15 * D], [15 * D, 15 * D, 17 * D]]
    return wg.Structure(
        np.array(x), 0.5 * D, wg.Box.cube(20 * D), [0] * 6 + [1, 1], [[k, k + 1] for k in range(5)]
    )


def test_rerun_records_the_structure_with_its_paths(tmp_path, capsys):
    hdf5.write(tmp_path / "row.h5", _row_with_voids())
    argv = ["analyze", str(tmp_path / "row.h5"), "--methods", "coordination,straight_paths"]
    argv += ["-o", str(tmp_path / "r.json"), "--rerun", str(tmp_path / "row.rrd"), "--device", "cpu"]
    rc = main(argv)
    assert rc == 0, capsys.readouterr().err
    rows = read_rrd(tmp_path / "row.rrd")
    assert [len(p) for p in frames(rows["world/particles"], "Points3D:positions")] == [8]  # voids drawn too
    chains = frames(rows["world/force_chains"], "LineStrips3D:strips")[0]
    assert len(chains) == 5  # the 5 contacts of the row (the voids are 2 d apart)
    paths = frames(rows["world/straight_paths"], "LineStrips3D:strips")[0]
    # a straight row of 6 holds 6 - l + 1 paths of length l: 4 + 3 + 2 + 1 = 10
    assert sorted(len(p) for p in paths) == [3] * 4 + [4] * 3 + [5] * 2 + [6]
    # the paths were found on the structure particles only and mapped back to them (index=):
    # every path point is a structure particle of the row, none is a void (at 15 d)
    pts = np.concatenate([np.asarray(p) for p in paths])
    assert np.allclose(pts[:, 1:], pts[0, 1:])  # all on the row's line (y = z = 5 d), voids off it
    assert json.loads((tmp_path / "r.json").read_text())["straight_paths"]["counts"]["6"] == 1


def test_rerun_writes_one_recording_per_input(tmp_path, capsys):
    s = _row_with_voids()
    hdf5.write(tmp_path / "a.h5", s)
    hdf5.write(tmp_path / "b.h5", s.select(np.arange(5)))
    argv = ["analyze", str(tmp_path / "a.h5"), str(tmp_path / "b.h5"), "--methods", "coordination"]
    argv += ["-o", str(tmp_path / "r.json"), "--rerun", str(tmp_path / "s.rrd"), "--device", "cpu"]
    assert main(argv) == 0, capsys.readouterr().err
    assert not (tmp_path / "s.rrd").exists()
    for stem, n in (("a", 8), ("b", 5)):
        rows = read_rrd(tmp_path / f"s_{stem}.rrd")  # <rrd stem>_<input stem>.rrd
        assert [len(p) for p in frames(rows["world/particles"], "Points3D:positions")] == [n]


@pytest.mark.parametrize("fails", ["plots", "rerun"])
def test_a_failing_later_output_leaves_no_report_behind(tmp_path, monkeypatch, capsys, fails):
    """The reports, table and figures are written together: when one of them fails (here a
    full disk while drawing figures or recording), none is left, not even a temporary."""
    import warpgel.viz
    import warpgel.viz.plots

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    if fails == "plots":
        monkeypatch.setattr(warpgel.viz.plots, "plot_report", full)
    else:
        monkeypatch.setattr(warpgel.viz, "record_structure", full, raising=False)
        monkeypatch.setattr("warpgel.viz.record.record_structure", full)
    s = _row_with_voids()
    hdf5.write(tmp_path / "a.h5", s)
    hdf5.write(tmp_path / "b.h5", s)
    before = sorted(p.name for p in tmp_path.iterdir())
    argv = ["analyze", str(tmp_path / "a.h5"), str(tmp_path / "b.h5"), "--methods", "coordination"]
    argv += ["-o", str(tmp_path / "r.json"), "--table", str(tmp_path / "t.csv"), "--device", "cpu"]
    argv += ["--plots", str(tmp_path / "p")] if fails == "plots" else ["--rerun", str(tmp_path / "s.rrd")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["warpgel: error: No space left on device"]
    assert sorted(p.name for p in tmp_path.iterdir()) == before
