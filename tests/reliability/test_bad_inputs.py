"""Issue 13 acceptance: bad input to any verb is exit 2 with one line on stderr, no traceback,
before anything runs; no output or temporary file is left and every input is byte-identical.

Each row runs `warpgel <argv>` in a folder holding the files of inputs.py (copied fresh for
every row). Classes covered: outputs that are inputs (also through a symlink) or files of
another kind; unwritable, empty and odd output paths (/proc, '', a folder, a file where a
folder goes) for -o, --checkpoint, --table, --plots, --export-paths, --out-dir, --rerun and
pipeline outputs; folders, missing and binary files as inputs, configs, pipelines and
checkpoints; seeds out of [0, 2**31 - 2]; wrong option values and types; HDF5 structures whose
arrays disagree; a box too large for float64 contacts; malformed extended XYZ (Origin, Lattice,
zero particles), empty and infinite text inputs; a later structure failing after a first one
analysed (no partial report).
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import time
from pathlib import Path

import pytest

from warpgel.cli import main

from .inputs import make_inputs

P = "--no-progress"
CPU = f"--device cpu {P}"
A = f"analyze in.h5 --methods coordination {CPU}"  # a valid analyze prefix
BIG = str(2**70)

ROWS = [
    # info, generate
    ("info-unknown-option", "info --bogus"),
    ("info-extra-argument", "info extra"),
    ("generate-no-generator", "generate"),
    ("generate-unknown", "generate bogus"),
    # demo
    ("demo-o-text-file", f"demo -o in.xyz {CPU}"),
    ("demo-o-proc", f"demo -o /proc/x.h5 {CPU}"),
    ("demo-o-folder", f"demo -o folder {CPU}"),
    ("demo-o-empty", f"demo -o '' {CPU}"),
    ("demo-plots-proc", f"demo --plots /proc/p {CPU}"),
    ("demo-plots-file", f"demo --plots in.h5 {CPU}"),
    ("demo-seed-negative", f"demo --seed -1 {CPU}"),
    ("demo-seed-huge", f"demo --seed {BIG} {CPU}"),
    ("demo-ns-small", f"demo --ns 10 {CPU}"),
    ("demo-phi", f"demo --phi -1 {CPU}"),
    ("demo-device", "demo --device tpu"),
    # analyze: outputs
    ("analyze-o-is-input-h5", f"{A} -o in.h5"),
    ("analyze-o-is-input-xyz", f"analyze in.xyz --diameter 5e-7 --methods coordination {CPU} -o in.xyz"),
    ("analyze-o-second-input", f"analyze in.h5 in.xyz --methods coordination {CPU} -o in.xyz"),
    ("analyze-o-component", f"analyze s.x --diameter 5e-7 --methods coordination {CPU} -o s.y"),
    ("analyze-o-other-kind", f"{A} -o not_warpgel.h5"),
    ("analyze-o-symlink-to-input", f"{A} -o in.h5.link"),
    ("analyze-o-proc", f"{A} -o /proc/x.json"),
    ("analyze-o-sys", f"{A} -o /sys/x.json"),
    ("analyze-o-empty", f"{A} -o ''"),
    ("analyze-o-folder", f"{A} -o folder"),
    ("analyze-o-under-file", f"{A} -o in.h5/r.json"),
    ("analyze-o-name-too-long", f"{A} -o {'r' * 250}.json"),
    ("analyze-table-proc", f"{A} -o r.json --table /proc/t.csv"),
    ("analyze-table-is-input", f"{A} -o r.json --table in.h5"),
    ("analyze-table-over-structure", f"{A} -o r.json --table in.xyz"),
    ("analyze-table-is-report", f"{A} -o r.json --table r.json"),
    ("analyze-plots-proc", f"{A} -o r.json --plots /proc/p"),
    ("analyze-plots-file", f"{A} -o r.json --plots in.xyz"),
    ("analyze-export-proc", f"{A} -o r.json --export-paths /proc/e"),
    ("analyze-export-file", f"{A} -o r.json --export-paths in.h5"),
    ("analyze-rerun-proc", f"{A} -o r.json --rerun /proc/x.rrd"),
    ("analyze-rerun-is-input", f"{A} -o r.json --rerun in.h5"),
    # analyze: inputs and values
    ("analyze-folder-input", f"analyze folder {CPU} -o r.json"),
    ("analyze-missing-input", f"analyze missing.h5 {CPU} -o r.json"),
    ("analyze-missing-component", f"analyze two.x --diameter 5e-7 {CPU} -o r.json"),
    ("analyze-unknown-format", f"analyze a.abc {CPU} -o r.json"),
    ("analyze-seed-negative", f"{A} -o r.json --seed -1"),
    ("analyze-seed-huge", f"{A} -o r.json --seed {BIG}"),
    ("analyze-seed-text", f"{A} -o r.json --seed one"),
    ("analyze-methods", f"analyze in.h5 --methods bogus {CPU} -o r.json"),
    ("analyze-tolerance", f"{A} -o r.json --tolerance 2"),
    ("analyze-diameter", f"{A} -o r.json --diameter -1"),
    ("analyze-diameter-nan", f"{A} -o r.json --diameter nan"),
    ("analyze-box", f"{A} -o r.json --box 0 1 1"),
    ("analyze-box-inf", f"{A} -o r.json --box inf 1 1"),
    ("analyze-theta", f"{A} -o r.json --theta-c 0"),
    ("analyze-pore-points", f"{A} -o r.json --pore-points 0"),
    ("analyze-pore-points-huge", f"{A} -o r.json --pore-points 1000000000000"),
    ("analyze-rdf-bins", f"{A} -o r.json --rdf-bins 0"),
    ("analyze-nc-max", f"{A} -o r.json --nc-max 1"),
    ("analyze-l-max", f"{A} -o r.json --l-max 2"),
    ("analyze-track", f"analyze s.txyz --diameter 5e-7 --methods coordination {CPU} -o r.json --track -1"),
    ("analyze-device", "analyze in.h5 --methods coordination --device tpu -o r.json"),
    ("analyze-closed-box-outside", f"{A} -o r.json --box 1e-7 1e-7 1e-7 --no-periodic"),
    (
        "analyze-later-structure-fails",
        f"analyze in.h5 one.xyz --diameter 5e-7 --box 2e-6 2e-6 2e-6 --methods coordination {CPU} -o r.json",
    ),
    # analyze: malformed HDF5 structures
    ("h5-radii-length", f"analyze radii_short.h5 {CPU} -o r.json"),
    ("h5-kind-length", f"analyze kind_long.h5 {CPU} -o r.json"),
    ("h5-bond-range", f"analyze bond_range.h5 {CPU} -o r.json"),
    ("h5-bond-shape", f"analyze bond_shape.h5 {CPU} -o r.json"),
    ("h5-positions-shape", f"analyze pos_shape.h5 {CPU} -o r.json"),
    ("h5-positions-nan", f"analyze pos_nan.h5 {CPU} -o r.json"),
    ("h5-positions-text", f"analyze pos_text.h5 {CPU} -o r.json"),
    ("h5-box-attribute", f"analyze box_short.h5 {CPU} -o r.json"),
    ("h5-not-warpgel", f"analyze not_warpgel.h5 {CPU} -o r.json"),
    ("h5-no-structure", f"analyze no_structure.h5 {CPU} -o r.json"),
    ("h5-garbage", f"analyze garbage.h5 {CPU} -o r.json"),
    ("h5-box-too-large", f"analyze huge_box.h5 --methods coordination {CPU} -o r.json"),
    ("h5-box-too-large-for-pores", f"analyze big_box.h5 --methods pore_sizes {CPU} -o r.json"),
    # analyze: malformed text structures
    ("extxyz-origin", f"analyze bad_origin.extxyz {CPU} -o r.json"),
    ("extxyz-origin-nan", f"analyze nan_origin.extxyz {CPU} -o r.json"),
    ("extxyz-lattice", f"analyze bad_lattice.extxyz {CPU} -o r.json"),
    ("extxyz-lattice-skew", f"analyze skew_lattice.extxyz {CPU} -o r.json"),
    ("extxyz-zero-particles", f"analyze zero.extxyz {CPU} -o r.json"),
    ("extxyz-kind", f"analyze kind7.extxyz {CPU} -o r.json"),
    ("extxyz-empty", f"analyze empty.extxyz {CPU} -o r.json"),
    ("xyz-empty", f"analyze empty.xyz {CPU} -o r.json"),
    ("xyz-infinite", f"analyze inf.xyz {CPU} -o r.json"),
    ("xyz-inf-token", f"analyze inf_token.xyz --diameter 5e-7 {CPU} -o r.json"),
    ("txyz-stack-number", f"analyze stack.txyz --diameter 5e-7 {CPU} -o r.json"),
    ("xyz-one-particle", f"analyze one.xyz {CPU} -o r.json"),
    # run
    ("run-folder", f"run folder {CPU}"),
    ("run-missing", f"run missing.toml {CPU}"),
    ("run-binary", f"run in.h5 {CPU}"),
    ("run-broken-toml", f"run broken.toml {CPU}"),
    ("run-out-dir-proc", f"run p.toml --out-dir /proc/o {CPU}"),
    ("run-out-dir-file", f"run p.toml --out-dir in.h5 {CPU}"),
    ("run-out-dir-empty", f"run p.toml --out-dir '' {CPU}"),
    ("run-output-is-input", f"run p_over.toml {CPU}"),
    ("run-missing-stage-input", f"run p_input.toml {CPU}"),
    ("run-recorder-proc", f"run p_rec.toml {CPU}"),
    ("run-seed-toml", f"run p_seed.toml {CPU}"),
    ("run-seed-option", f"run p.toml --seed -1 {CPU}"),
    ("run-device-toml", f"run p_device.toml {P}"),
    ("run-device-option", f"run p.toml --device tpu {P}"),
    ("run-stage-type", f"run p_type.toml {CPU}"),
    ("run-wrong-type", f"run p_ns.toml {CPU}"),
    # generate vem
    ("vem-o-proc", f"generate vem --ns 60 -o /proc/x.h5 {CPU}"),
    ("vem-o-empty", f"generate vem --ns 60 -o '' {CPU}"),
    ("vem-o-folder", f"generate vem --ns 60 -o folder {CPU}"),
    ("vem-o-text-file", f"generate vem --ns 60 -o in.xyz {CPU}"),
    ("vem-o-is-config", f"generate vem --config vem.toml -o vem.toml {CPU}"),
    ("vem-o-is-resume", f"generate vem --resume in.h5 -o in.h5 {CPU}"),
    ("vem-o-symlink-resume", f"generate vem --resume in.h5 -o in.h5.link {CPU}"),
    ("vem-checkpoint-folder", f"generate vem --ns 60 --checkpoint folder -o v.h5 {CPU}"),
    ("vem-checkpoint-proc", f"generate vem --ns 60 --checkpoint /proc/c.h5 -o v.h5 {CPU}"),
    ("vem-checkpoint-is-o", f"generate vem --ns 60 --checkpoint v.h5 -o v.h5 {CPU}"),
    ("vem-rerun-proc", f"generate vem --ns 60 -o v.h5 --rerun /proc/x.rrd {CPU}"),
    ("vem-config-folder", f"generate vem --config folder {CPU}"),
    ("vem-config-missing", f"generate vem --config missing.toml {CPU}"),
    ("vem-config-binary", f"generate vem --config in.h5 {CPU}"),
    ("vem-config-wrong-type", f"generate vem --config vem_bad.toml {CPU}"),
    ("vem-config-broken", f"generate vem --config broken.toml {CPU}"),
    ("vem-resume-folder", f"generate vem --resume folder {CPU}"),
    ("vem-resume-missing", f"generate vem --resume missing.h5 {CPU}"),
    ("vem-resume-not-checkpoint", f"generate vem --resume in.h5 -o v.h5 {CPU}"),
    ("vem-seed-negative", f"generate vem --ns 60 --seed -1 -o v.h5 {CPU}"),
    ("vem-seed-huge", f"generate vem --ns 60 --seed {BIG} -o v.h5 {CPU}"),
    ("vem-phi", f"generate vem --phi 2 -o v.h5 {CPU}"),
    ("vem-ns-text", f"generate vem --ns abc -o v.h5 {CPU}"),
    ("vem-too-dilute", f"generate vem --ns 60 --phi 1e-30 -o v.h5 {CPU}"),  # voids 1e10 r_S: tables
    ("vem-wall-limit", f"generate vem --ns 60 --checkpoint c.h5 --wall-limit abc -o v.h5 {CPU}"),
    ("vem-device", f"generate vem --ns 60 -o v.h5 --device tpu {P}"),
    # generate bd
    ("bd-no-output", f"generate bd {CPU}"),
    ("bd-o-proc", f"generate bd -o /proc/x.h5 {CPU}"),
    ("bd-o-folder", f"generate bd -o folder {CPU}"),
    ("bd-o-text-file", f"generate bd -o in.xyz {CPU}"),
    ("bd-checkpoint-folder", f"generate bd -o b.h5 --checkpoint folder {CPU}"),
    ("bd-config-folder", f"generate bd -o b.h5 --config folder {CPU}"),
    ("bd-resume-folder", f"generate bd --resume folder {CPU}"),
    ("bd-resume-not-checkpoint", f"generate bd --resume in.h5 {CPU}"),
    ("bd-seed", f"generate bd -o b.h5 --seed -1 {CPU}"),
    ("bd-phi", f"generate bd -o b.h5 --phi 0.9 {CPU}"),
    # export
    ("export-o-suffix", f"export in.h5 -o in.h5 {CPU}"),
    ("export-o-is-input", f"export in.extxyz -o in.extxyz {CPU}"),
    ("export-o-symlink-to-input", f"export in.extxyz -o in_link.extxyz {CPU}"),
    ("export-o-proc", f"export in.h5 -o /proc/x.extxyz {CPU}"),
    ("export-o-folder", f"export in.h5 -o dir.extxyz {CPU}"),
    ("export-o-binary", f"export in.h5 -o bin.data {CPU}"),
    ("export-folder-input", f"export folder -o x.extxyz {CPU}"),
    ("export-missing-input", f"export missing.h5 -o x.extxyz {CPU}"),
    ("export-units", f"export in.h5 -o x.extxyz --units bogus {CPU}"),
    ("export-snapshot", f"export in.h5 -o x.extxyz --snapshot 3 {CPU}"),
    ("export-bad-structure", f"export radii_short.h5 -o x.extxyz {CPU}"),
    ("export-bad-snapshot", f"export snap.h5 -o x.extxyz --snapshot 1 {CPU}"),
    # plot
    ("plot-o-proc", f"plot report.json -o /proc/p {CPU}"),
    ("plot-o-file", f"plot report.json -o in.xyz {CPU}"),
    ("plot-folder-input", f"plot folder -o p {CPU}"),
    ("plot-missing-input", f"plot missing.json -o p {CPU}"),
    ("plot-format", f"plot report.json -o p --format bmp {CPU}"),
    ("plot-garbage-json", f"plot garbage.json -o p {CPU}"),
    # view
    ("view-folder", f"view folder {P}"),
    ("view-missing", f"view missing.rrd {P}"),
    ("view-not-recording", f"view in.h5 {P}"),
    ("view-port", f"view rec.rrd --port 70000 --dry-run {P}"),
    # relax
    ("relax-o-is-input", f"relax in.h5 -o in.h5 {CPU}"),
    ("relax-o-proc", f"relax in.h5 -o /proc/x.h5 {CPU}"),
    ("relax-o-other-kind", f"relax in.h5 -o report.json {CPU}"),
    ("relax-missing-input", f"relax missing.h5 -o r.h5 {CPU}"),
    ("relax-folder-input", f"relax folder -o r.h5 {CPU}"),
    ("relax-garbage-h5", f"relax garbage.h5 -o r.h5 {CPU}"),
    ("relax-mode", f"relax in.h5 -o r.h5 --mode bogus {CPU}"),
    ("relax-seed-negative", f"relax in.h5 -o r.h5 --seed -1 {CPU}"),
    # shear
    ("shear-o-is-input", f"shear in.h5 -o in.h5 {CPU}"),
    ("shear-o-proc", f"shear in.h5 -o /proc/x.h5 {CPU}"),
    ("shear-missing-input", f"shear missing.h5 -o s.h5 {CPU}"),
    ("shear-radii-short", f"shear radii_short.h5 -o s.h5 {CPU}"),
    ("shear-steps-zero", f"shear in.h5 -o s.h5 --steps-per-cycle 0 {CPU}"),
    ("shear-strain-above-1", f"shear in.h5 -o s.h5 --max-strain 2 {CPU}"),
    ("shear-kn-text", f"shear in.h5 -o s.h5 --kn soft {CPU}"),
    ("shear-seed-huge", f"shear in.h5 -o s.h5 --seed {BIG} {CPU}"),
    ("shear-rerun-proc", f"shear in.h5 -o s.h5 --rerun /proc/x.rrd {CPU}"),
    # compress
    ("compress-o-is-input", f"compress in.h5 -o in.h5 {CPU}"),
    ("compress-o-folder", f"compress in.h5 -o folder {CPU}"),
    ("compress-lateral", f"compress in.h5 -o c.h5 --lateral sideways {CPU}"),
    ("compress-strain-negative", f"compress in.h5 -o c.h5 --max-strain -0.1 {CPU}"),
    ("compress-garbage-h5", f"compress garbage.h5 -o c.h5 {CPU}"),
    # sweep
    ("sweep-missing", "sweep missing.toml -o sw"),
    ("sweep-folder-file", "sweep folder -o sw"),
    ("sweep-binary", "sweep in.h5 -o sw"),
    ("sweep-broken-toml", "sweep broken.toml -o sw"),
    ("sweep-o-file", "sweep broken.toml -o in.h5"),
    ("sweep-collect-missing", "sweep collect missing_dir -o t.csv"),
    ("sweep-collect-o-input", "sweep collect folder -o in.h5"),
]


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("inputs")
    make_inputs(d)
    return d


def _snapshot(d: Path) -> dict[str, str]:
    """Relative path -> content hash (or kind) of everything under d, hidden files included."""
    out = {}
    for root, dirs, files in os.walk(d):
        for name in dirs + files:
            p = Path(root) / name
            rel = str(p.relative_to(d))
            if p.is_symlink():
                out[rel] = "link:" + os.readlink(p)
            elif p.is_dir():
                out[rel] = "dir"
            else:
                out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def test_the_table_is_large_and_covers_every_verb():
    assert len(ROWS) >= 60 and len({r for r, _ in ROWS}) == len(ROWS)
    verbs = {
        shlex.split(a)[0] + (" " + shlex.split(a)[1] if a.startswith("generate ") else "") for _, a in ROWS
    }
    for verb in (
        "info",
        "demo",
        "analyze",
        "run",
        "generate vem",
        "generate bd",
        "export",
        "plot",
        "view",
        "relax",
        "shear",
        "compress",
        "sweep",
    ):
        assert verb in verbs, verb


@pytest.mark.parametrize("argv", [a for _, a in ROWS], ids=[r for r, _ in ROWS])
def test_bad_input_is_one_line_exit_2_and_touches_nothing(argv, pristine, tmp_path, monkeypatch, capfd):
    work = tmp_path / "w"
    shutil.copytree(pristine, work, symlinks=True)
    monkeypatch.chdir(work)
    before = _snapshot(work)
    t0 = time.perf_counter()
    try:
        rc = main(shlex.split(argv))
    except SystemExit as e:  # argparse
        rc = e.code
    elapsed = time.perf_counter() - t0
    err = capfd.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err and lines[0].startswith("warpgel"), err
    assert "np.float64" not in err and "Unable to synchronously" not in err, err
    assert _snapshot(work) == before  # no output, no temporary, every input byte-identical
    assert elapsed < 20, f"{elapsed:.1f} s: a bad input must fail before anything runs"
