"""Native HDF5 run files (format "warpgel/1", layout in docs/format.md), written atomically."""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path

import h5py
import numpy as np

from .._version import __version__
from ..box import Box
from ..errors import FileFormatError, InputError
from ..structure import Structure
from .atomic import atomic_path

FORMAT = "warpgel/1"


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, Box):
        return o.to_dict()
    return str(o)


def provenance(device: str = "cpu", seed: int | None = None) -> dict:
    """Root attributes every run file carries."""
    import warp as wp

    return {
        "format": FORMAT,
        "warpgel_version": __version__,
        "warp_version": wp.config.version,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "device": str(device),
        "seed": -1 if seed is None else int(seed),
    }


def write_structure_group(g: h5py.Group, s: Structure) -> None:
    g.create_dataset("positions", data=s.positions.astype(np.float64))
    g.create_dataset("radii", data=s.radii.astype(np.float64))
    g.create_dataset("kind", data=s.kind.astype(np.int8))
    g.attrs["box"] = s.box.L
    g.attrs["periodic"] = np.array(s.box.periodic, dtype=bool)
    if s.bonds is not None and len(s.bonds):
        g.create_dataset("bonds", data=s.bonds.astype(np.int32))


def _array(g: h5py.Group, name: str, dtype, where: str) -> np.ndarray | None:
    """Dataset `name` of `g` as a numpy array of `dtype`; None if absent."""
    if name not in g:
        return None
    d = g[name]
    if not isinstance(d, h5py.Dataset):
        raise FileFormatError(f"{where}{g.name}/{name} is a group, not a dataset")
    try:
        return np.asarray(d[()], dtype=dtype)
    except (TypeError, ValueError, OSError):
        raise FileFormatError(f"{where}{g.name}/{name} does not hold numbers ({d.dtype})") from None


def _attr(g: h5py.Group, name: str, dtype, where: str) -> np.ndarray:
    if name not in g.attrs:
        raise FileFormatError(f"{where}missing attribute {name!r} of {g.name}")
    try:
        v = np.asarray(g.attrs[name], dtype=dtype)
    except (TypeError, ValueError, OSError):
        raise FileFormatError(f"{where}attribute {name!r} of {g.name} does not hold numbers") from None
    if v.size not in (1, 3):
        raise FileFormatError(f"{where}attribute {name!r} of {g.name} needs 3 values, has {v.size}")
    return np.broadcast_to(v.reshape(-1), (3,))


def read_structure_group(g: h5py.Group, where: str = "") -> Structure:
    """A Structure from a group written by write_structure_group; every array length checked
    (FileFormatError naming the file and dataset)."""
    where = f"{where}: " if where else ""
    if not isinstance(g, h5py.Group):
        raise FileFormatError(f"{where}{g.name} is not a group")
    L = _attr(g, "box", np.float64, where)
    periodic = _attr(g, "periodic", bool, where)
    x = _array(g, "positions", np.float64, where)
    r = _array(g, "radii", np.float64, where)
    if x is None or r is None:
        raise FileFormatError(f"{where}missing {'positions' if x is None else 'radii'} in {g.name}")
    k = _array(g, "kind", np.int64, where)
    b = _array(g, "bonds", np.int64, where)
    if x.ndim != 2 or x.shape[1] != 3:
        raise FileFormatError(f"{where}{g.name}/positions must be (N, 3), has shape {x.shape}")
    n = x.shape[0]
    if n == 0:
        raise FileFormatError(f"{where}{g.name} holds no particles")
    for name, arr in (("radii", r), ("kind", k)):
        if arr is not None and arr.shape != (n,) and not (name == "radii" and arr.ndim == 0):
            raise FileFormatError(
                f"{where}{g.name}/{name} has shape {arr.shape}, but there are {n} positions"
            )
    if k is not None and np.any((k < 0) | (k > 2)):
        raise FileFormatError(f"{where}{g.name}/kind holds {int(k[(k < 0) | (k > 2)][0])}: kinds are 0, 1, 2")
    if b is not None:
        if b.size and (b.ndim != 2 or b.shape[1] != 2):
            raise FileFormatError(f"{where}{g.name}/bonds must be (M, 2), has shape {b.shape}")
        bad = (b < 0) | (b >= n)
        if bad.any():
            raise FileFormatError(
                f"{where}{g.name}/bonds refers to particle {int(b[bad][0])}, but there are {n} (0..{n - 1})"
            )
    try:
        return Structure(x, r, Box(L, periodic), k, b)
    except InputError as e:
        raise FileFormatError(f"{where}{e}") from None


def write(
    path,
    structure: Structure,
    *,
    params: dict | None = None,
    series: dict | None = None,
    results: dict | None = None,
    snapshots: dict | None = None,
    extra: dict | None = None,
    device: str = "cpu",
    seed: int | None = None,
) -> Path:
    """Write one run file atomically.

    series: name -> 1-D array; results: name -> scalar; snapshots: key -> dict of arrays
    (e.g. {"positions": ..., "radii": ...}); extra: group name -> dict of arrays.
    """
    path = Path(path)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        for k, v in provenance(device, seed).items():
            f.attrs[k] = v
        write_structure_group(f.create_group("structure"), structure)
        p = f.create_group("params")
        p.attrs["json"] = json.dumps(params or {}, default=_json_default, sort_keys=True)
        sg = f.create_group("series")
        for k, v in (series or {}).items():
            sg.create_dataset(k, data=np.asarray(v))
        rg = f.create_group("results")
        for k, v in (results or {}).items():
            rg.attrs[k] = v
        if snapshots:
            snap = f.create_group("snapshots")
            for key, arrays in snapshots.items():
                gk = snap.create_group(str(key))
                for name, arr in arrays.items():
                    gk.create_dataset(name, data=np.asarray(arr))
        for gname, arrays in (extra or {}).items():
            gg = f.require_group(gname)
            for name, arr in arrays.items():
                if np.ndim(arr) == 0 and not isinstance(arr, np.ndarray):
                    gg.attrs[name] = arr
                else:
                    gg.create_dataset(name, data=np.asarray(arr))
    return path


def _open(path) -> h5py.File:
    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"{path}: no such file")
    if path.is_dir():
        raise FileFormatError(f"{path}: is a folder, not an HDF5 file")
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        why = "permission denied" if isinstance(e, PermissionError) else "not an HDF5 file, or damaged"
        raise FileFormatError(f"{path}: not a readable HDF5 file ({why})") from None
    fmt = f.attrs.get("format", None)
    if fmt is None or not str(fmt).startswith("warpgel/"):
        f.close()
        raise FileFormatError(f"{path}: not a warpgel file (no format attribute 'warpgel/N')")
    return f


def _group(f: h5py.File, name: str, path) -> h5py.Group:
    if name not in f or not isinstance(f[name], h5py.Group):
        raise FileFormatError(f"{path}: no /{name} group")
    return f[name]


def read_structure(path) -> Structure:
    with _open(path) as f:
        return _translated(path, lambda: read_structure_group(_group(f, "structure", path), str(path)))


def _translated(path, read):
    """Run a read; HDF5 library errors (damaged datasets, bad JSON) become FileFormatErrors."""
    try:
        return read()
    except (OSError, KeyError, RuntimeError) as e:
        raise FileFormatError(f"{path}: damaged or unreadable HDF5 content ({type(e).__name__})") from None
    except json.JSONDecodeError:
        raise FileFormatError(f"{path}: /params holds malformed JSON") from None


def read(path) -> dict:
    """Whole run file as a dict: attrs, structure, params, series, results, snapshots."""
    with _open(path) as f:
        return _translated(path, lambda: _read_all(f, path))


def _read_all(f: h5py.File, path) -> dict:
    out = {"attrs": dict(f.attrs), "structure": read_structure_group(_group(f, "structure", path), str(path))}
    out["params"] = json.loads(f["params"].attrs.get("json", "{}")) if "params" in f else {}
    out["series"] = {k: np.asarray(v) for k, v in f["series"].items()} if "series" in f else {}
    out["results"] = dict(f["results"].attrs) if "results" in f else {}
    out["snapshots"] = (
        {k: {n: np.asarray(d) for n, d in g.items()} for k, g in f["snapshots"].items()}
        if "snapshots" in f
        else {}
    )
    return out
