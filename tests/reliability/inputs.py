"""The files the bad-input table starts from: tiny valid inputs and malformed ones."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

import warpgel as wg
from warpgel.io import hdf5

D = 5e-7  # particle diameter [m]


def lattice(n_side: int = 2) -> wg.Structure:
    """n_side^3 touching spheres of diameter D on a simple cubic lattice, periodic box 2 n_side D."""
    g = np.stack(np.meshgrid(*[np.arange(n_side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    return wg.Structure((g + 0.5) * D, D / 2, wg.Box.cube(2 * n_side * D), bonds=[[0, 1]])


def _raw_h5(path: Path, positions, radii, kind=None, bonds=None, box=(4 * D,) * 3, fmt="warpgel/1"):
    """An HDF5 file with a /structure group written by hand (any shapes, no checks)."""
    with h5py.File(path, "w") as f:
        if fmt:
            f.attrs["format"] = fmt
        g = f.create_group("structure")
        g.create_dataset("positions", data=positions)
        g.create_dataset("radii", data=radii)
        if kind is not None:
            g.create_dataset("kind", data=kind)
        if bonds is not None:
            g.create_dataset("bonds", data=bonds)
        g.attrs["box"] = np.asarray(box, dtype=np.float64)
        g.attrs["periodic"] = np.array([True, True, True])


def _text(path: Path, rows) -> None:
    path.write_text("".join("\t".join(repr(float(v)) for v in r) + "\n" for r in rows))


def _extxyz(path: Path, header: str, rows, count=None) -> None:
    body = "".join("X " + " ".join(repr(float(v)) for v in r) + "\n" for r in rows)
    path.write_text(f"{len(rows) if count is None else count}\n{header}\n{body}")


def make_inputs(d: Path) -> None:
    """Every input file the table refers to, in folder d."""
    s = lattice()
    x = s.positions
    hdf5.write(d / "in.h5", s, params={"rho_s": 1000.0})
    n = len(x)
    snap = {"00001": {"positions": x, "radii": np.full(n - 2, D / 2)}}  # radii of 6 for 8 positions
    hdf5.write(d / "snap.h5", s, snapshots=snap)
    _text(d / "in.xyz", x)
    _text(d / "one.xyz", x[:1])
    lat = f'Lattice="{4 * D} 0 0 0 {4 * D} 0 0 0 {4 * D}" Properties=species:S:1:pos:R:3'
    _extxyz(d / "in.extxyz", lat, x)
    (d / "s.txyz").write_text(
        "".join(f"{k}\t" + "\t".join(map(repr, r.tolist())) + "\n" for k in (0, 1) for r in x)
    )
    for a, suffix in enumerate((".x", ".y", ".z")):
        (d / f"s{suffix}").write_text("".join(f"{v!r}\n" for v in x[:, a].tolist()))
    for a, suffix in enumerate((".x", ".y")):
        (d / f"two{suffix}").write_text("".join(f"{v!r}\n" for v in x[:, a].tolist()))
    (d / "folder").mkdir()
    (d / "dir.extxyz").mkdir()
    (d / "in.h5.link").symlink_to("in.h5")
    (d / "in_link.extxyz").symlink_to("in.extxyz")
    # malformed HDF5 structures
    _raw_h5(d / "radii_short.h5", x, np.full(n - 1, D / 2))
    _raw_h5(d / "kind_long.h5", x, np.full(n, D / 2), kind=np.zeros(n + 3, dtype=np.int8))
    _raw_h5(d / "bond_range.h5", x, np.full(n, D / 2), bonds=np.array([[0, n + 5]]))
    _raw_h5(d / "bond_shape.h5", x, np.full(n, D / 2), bonds=np.arange(9).reshape(3, 3))
    _raw_h5(d / "pos_shape.h5", x[:, :2], np.full(n, D / 2))
    _raw_h5(d / "pos_nan.h5", np.where(np.arange(n)[:, None] == 3, np.nan, x), np.full(n, D / 2))
    _raw_h5(d / "pos_text.h5", np.array([b"a", b"b"]), np.full(2, D / 2))
    _raw_h5(d / "not_warpgel.h5", x, np.full(n, D / 2), fmt=None)
    _raw_h5(d / "huge_box.h5", x, np.full(n, D / 2), box=(1e7,) * 3)  # 2e13 particle sizes
    _raw_h5(d / "big_box.h5", x, np.full(n, D / 2), box=(1.0,) * 3)  # 2e6: pore bins 1e8
    _raw_h5(d / "box_short.h5", x, np.full(n, D / 2), box=(1.0, 1.0))
    with h5py.File(d / "no_structure.h5", "w") as f:
        f.attrs["format"] = "warpgel/1"
    (d / "garbage.h5").write_text("not an HDF5 file\n")
    (d / "bin.data").write_bytes(b"\0\1\2binary")
    # malformed text structures
    _extxyz(d / "bad_origin.extxyz", lat + ' Origin="1 2"', x)
    _extxyz(d / "nan_origin.extxyz", lat + ' Origin="nan 0 0"', x)
    _extxyz(d / "bad_lattice.extxyz", 'Lattice="1 0 0 0 1" Properties=species:S:1:pos:R:3', x)
    _extxyz(d / "skew_lattice.extxyz", 'Lattice="1 1 0 0 1 0 0 0 1" Properties=species:S:1:pos:R:3', x)
    _extxyz(d / "zero.extxyz", lat, [], count=0)
    _extxyz(d / "kind7.extxyz", lat.replace("pos:R:3", "pos:R:3:kind:I:1"), np.c_[x, np.full(n, 7)])
    (d / "empty.extxyz").write_text("")
    (d / "empty.xyz").write_text("\n# nothing\n")
    _text(d / "inf.xyz", np.where(np.arange(n)[:, None] == 2, np.inf, x))
    (d / "inf_token.xyz").write_text("1e-6\t1e-6\tinf\n2e-6\t1e-6\t1e-6\n")
    (d / "stack.txyz").write_text("0.5\t1e-6\t1e-6\t1e-6\n1\t2e-6\t1e-6\t1e-6\n")
    (d / "a.abc").write_text("1 2 3\n")
    # configs, pipelines, results, recordings
    (d / "vem.toml").write_text("ns = 60\n")
    (d / "vem_bad.toml").write_text('ns = "60"\n')
    (d / "broken.toml").write_text("ns = = 60\n")
    bond = '[pipeline]\nout_dir = "o"\ndevice = "cpu"\n[[stage]]\ntype = "bond"\ninput = "in.h5"\n'
    (d / "p.toml").write_text(bond)
    (d / "p_over.toml").write_text(bond.replace('out_dir = "o"', 'out_dir = "."') + 'output = "in.h5"\n')
    (d / "p_seed.toml").write_text(bond.replace('device = "cpu"', "seed = -1"))
    (d / "p_device.toml").write_text(bond.replace('"cpu"', '"tpu"'))
    (d / "p_type.toml").write_text(bond.replace('"bond"', '"bogus"'))
    (d / "p_input.toml").write_text(bond.replace("in.h5", "missing.h5"))
    (d / "p_ns.toml").write_text('[[stage]]\ntype = "vem"\n[stage.params]\nns = "60"\n')
    (d / "p_rec.toml").write_text(bond + '[[stage.recorder]]\ntype = "series"\npath = "/proc/trace.h5"\n')
    (d / "report.json").write_text(json.dumps({"meta": {"label": "x"}, "coordination": {"mean": 3.0}}))
    (d / "garbage.json").write_text("{not json")
    (d / "rec.rrd").write_bytes(b"RRF2")
