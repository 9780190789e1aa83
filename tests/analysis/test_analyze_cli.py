"""`warpgel analyze`: reports with the binding keys, batch mode, table, plots, exports, errors."""

import csv
import json

import numpy as np
import pytest

import warpgel
from warpgel import io
from warpgel.cli import main
from warpgel.io import text

BINDING = {
    "coordination": {"mean", "std", "histogram"},
    "rdf": {"r", "g"},
    "bond_angles": {"theta", "p"},
    "common_neighbors": {"CN"},
    "dihedral_angles": {"xi", "p"},
    "straight_paths": {"theta_c", "l_max", "counts", "lambda", "r2", "mean_length", "at_least"},
    "pore_sizes": {"r", "E_V", "P_greater", "a", "b", "r2", "I_ps"},
    "density_fluctuation": {"n_c", "l_c", "sigma_over_E", "I_df"},
    "voronoi": {"nu", "p", "k_fit", "k_empirical", "r2"},
    "clusters": {"sizes", "percolating"},
}
TOPOLOGY = "coordination,rdf,bond_angles,common_neighbors,dihedral_angles,straight_paths,clusters"


def gel(rng, n_cells=4, keep=0.7, d=1.0):
    """Jittered fcc with vacancies: contacts, straight paths along <110>, one cluster."""
    a = d * np.sqrt(2.0)
    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    g = np.stack(np.meshgrid(*[np.arange(n_cells)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = ((g[:, None, :] + base[None]) * a).reshape(-1, 3)
    x = x[np.sort(rng.choice(len(x), int(keep * len(x)), replace=False))]
    x = x + rng.normal(0, 1e-3 * d, x.shape)
    return warpgel.Structure(x, d / 2, warpgel.Box(n_cells * a))


def run(args, capsys):
    rc = main(["analyze", *map(str, args), "--device", "cpu", "--no-progress"])
    out = capsys.readouterr()
    return rc, out.err


def test_single_text_file_full_suite(tmp_path, rng, capsys):
    s = gel(rng)
    p = tmp_path / "gel.xyz"
    text.write_xyz(p, s.positions)
    L = s.box.L
    rc, err = run(
        [
            p,
            "--diameter",
            1.0,
            "--box",
            *L,
            "--pore-points",
            20000,
            "--nc-max",
            6,
            "--l-max",
            12,
            "-o",
            tmp_path / "report.json",
            "--table",
            tmp_path / "table.csv",
            "--plots",
            tmp_path / "plots",
            "--export-paths",
            tmp_path / "paths",
        ],
        capsys,
    )
    assert rc == 0, err
    rep = json.loads((tmp_path / "report.json").read_text())
    for key, fields in BINDING.items():
        assert fields <= set(rep[key]), key
    sp = rep["straight_paths"]
    assert sp["l_max"] == 12 and list(sp["counts"]) == [str(l) for l in range(3, 13)]
    assert set(sp["at_least"]) == {"4", "5"}
    assert rep["meta"]["n_particles"] == s.n and rep["meta"]["d0"] == 1.0
    assert rep["coordination"]["mean"] > 4
    assert rep["clusters"]["percolating"] == {"x": True, "y": True, "z": True}
    rows = list(csv.DictReader((tmp_path / "table.csv").open()))
    assert len(rows) == 1 and float(rows[0]["z_mean"]) == pytest.approx(rep["coordination"]["mean"])
    pngs = {q.stem for q in (tmp_path / "plots").glob("*.png")}
    assert pngs == set(k for k in BINDING if k in rep)
    ids = np.loadtxt(tmp_path / "paths" / "straight_paths_l03.txt", dtype=int, ndmin=2)
    assert ids.shape == (sp["counts"]["3"], 3)
    coords = np.loadtxt(tmp_path / "paths" / "straight_path_particles.xyz", ndmin=2)
    assert coords.shape[1] == 3 and 0 < coords.shape[0] <= s.n


def test_batch_mode(tmp_path, rng, capsys):
    s1, s2 = gel(rng), gel(rng, keep=0.6)
    io.write(tmp_path / "one.h5", s1)
    text.write_xyz(tmp_path / "two.xyz", s2.positions)
    text.write_frames(tmp_path / "three.txyz", [s1, s2], stacks=[0, 5])
    L = s1.box.L
    rc, err = run(
        [
            tmp_path / "one.h5",
            tmp_path / "two.xyz",
            tmp_path / "three.txyz",
            "--methods",
            TOPOLOGY,
            "--diameter",
            1.0,
            "--box",
            *L,
            "-o",
            tmp_path / "out" / "report.json",
            "--table",
            tmp_path / "out" / "table.csv",
        ],
        capsys,
    )
    assert rc == 0, err
    names = sorted(q.name for q in (tmp_path / "out").glob("*.json"))
    assert names == ["report.json", "report_three_t0.json", "report_three_t5.json", "report_two.json"]
    rows = list(csv.DictReader((tmp_path / "out" / "table.csv").open()))
    assert [r["label"] for r in rows] == ["one", "two", "three_t0", "three_t5"]
    first = json.loads((tmp_path / "out" / "report.json").read_text())
    t0 = json.loads((tmp_path / "out" / "report_three_t0.json").read_text())
    # The HDF5 file and stack 0 hold the same structure.
    assert first["straight_paths"] == t0["straight_paths"]
    assert first["coordination"] == t0["coordination"]
    assert "pore_sizes" not in first and set(first) == set(TOPOLOGY.split(",")) | {"meta"}
    assert rows[3]["stack"] == "5"


def test_voids_are_dropped(tmp_path, rng, capsys):
    s = gel(rng)
    kind = np.zeros(s.n, dtype=np.int8)
    kind[::3] = warpgel.VOID
    io.write(tmp_path / "v.h5", warpgel.Structure(s.positions, s.radii, s.box, kind))
    args = [tmp_path / "v.h5", "--methods", "coordination,straight_paths", "-o", tmp_path / "r.json"]
    rc, err = run([*args, "--export-paths", tmp_path / "paths"], capsys)
    assert rc == 0, err
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["meta"]["n_particles"] == s.n - kind.astype(bool).sum() and rep["meta"]["n_total"] == s.n
    # Exported ids are indices in the input file: structure particles only, chains of contacts.
    ids = np.loadtxt(tmp_path / "paths" / "straight_paths_l03.txt", dtype=int, ndmin=2)
    assert ids.shape[0] == rep["straight_paths"]["counts"]["3"] > 0
    assert np.all(kind[ids] == 0)
    d = s.box.minimum_image(s.positions[ids[:, 1:]] - s.positions[ids[:, :-1]])
    assert np.all(np.linalg.norm(d, axis=-1) <= 1.01)


def test_tracking_stacked_input(tmp_path, rng, capsys):
    s = gel(rng)
    frames = [s.positions + k * rng.normal(0, 0.02, s.positions.shape) for k in range(3)]
    text.write_frames(tmp_path / "stack.txyz", frames, stacks=[0, 1, 3])
    L = s.box.L
    out = tmp_path / "r.json"
    args = [tmp_path / "stack.txyz", "--methods", "coordination", "--diameter", 1, "--box", *L, "-o", out]
    rc, err = run([*args, "--track", 0.3, "--track-memory", 1], capsys)
    assert rc == 0, err
    traj = np.loadtxt(tmp_path / "r_stack_trajectories.txt", ndmin=2)
    assert traj.shape == (3 * s.n, 5)
    assert set(traj[:, 1].astype(int)) == {0, 1, 3}
    assert len(np.unique(traj[:, 0])) == s.n
    rep = json.loads(out.read_text())
    assert rep["tracking"]["n_trajectories"] == s.n
    assert json.loads((tmp_path / "r_stack_t3.json").read_text())["meta"]["stack"] == 3


@pytest.mark.parametrize(
    "setup, args, message",
    [
        (lambda d: d / "a.xyz", ["--methods", "coordination,bogus"], "unknown analysis method 'bogus'"),
        (lambda d: d / "missing.xyz", [], "missing.xyz: no such file"),
        (lambda d: (d / "bad.xyz").write_text("1\t2\t3\n1\tx\t3\n") and d / "bad.xyz", [], "bad.xyz:2:"),
        (lambda d: d / "a.xyz", ["--tolerance", "-1"], "tolerance"),
        (lambda d: d / "a.abc", [], "unknown format"),
    ],
)
def test_bad_input_one_line_exit_2(tmp_path, rng, capsys, setup, args, message):
    text.write_xyz(tmp_path / "a.xyz", gel(rng).positions)
    (tmp_path / "a.abc").write_text("x")
    path = setup(tmp_path)
    rc, err = run([path, *args, "--diameter", 1, "-o", tmp_path / "r.json"], capsys)
    assert rc == 2
    lines = [line for line in err.splitlines() if line.startswith("warpgel: error")]
    assert len(lines) == 1 and message in lines[0]
    assert not (tmp_path / "r.json").exists()


def test_inferred_box_note(tmp_path, rng, capsys):
    text.write_xyz(tmp_path / "a.xyz", gel(rng).positions)
    rc, err = run(
        [tmp_path / "a.xyz", "--methods", "coordination", "--no-periodic", "-o", tmp_path / "r.json"], capsys
    )
    assert rc == 0
    assert "note:" in err and "bounding box" in err and "diameter" in err
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["meta"]["periodic"] == [False, False, False]
    assert rep["meta"]["d0"] == pytest.approx(1.0, abs=0.01)
