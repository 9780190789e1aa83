"""Text formats of the thesis software (appendix A.1) and extended XYZ for OVITO.

- `.x`, `.y`, `.z`: three files with the same stem, one coordinate per line; opening any one
  of them reads all three.
- `.xyz`: one particle per line, x, y, z separated by tabs (any whitespace is accepted on
  reading). A `.xyz` file whose first line is a single integer is read as extended XYZ.
- `.txyz`: "stacked" data, a stack (frame) number then x, y, z per line, tab-separated.
- `.extxyz`: extended XYZ with box, origin, periodicity, radii and kinds, which OVITO and
  ASE open (`warpgel.io.extxyz`; bonds go to a LAMMPS data file, `warpgel.io.lammps`).

Blank lines and lines starting with '#' are skipped. Malformed files (ragged rows, text where
a number belongs, NaN or infinite values, no particles) raise FileFormatError naming the file
and line.

The thesis formats hold coordinates only. Numbers are taken as metres (results of the
analysis are in particle diameters, so any unit works when the diameter and box use the same
one). `read` needs the particle diameter and the box: without `diameter` it is estimated as
the median nearest-neighbour distance (touching particles of a gel), without `box` it is the
bounding box of the spheres (centres -/+ d/2 along every axis; positions are shifted so its
corner sits at the origin, the shift is kept in `structure.attrs["origin"]`). Both estimates
are announced with a warning.
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np

from ..box import Box
from ..errors import FileFormatError, InputError
from ..structure import Structure
from . import extxyz
from .atomic import atomic_path

COMPONENT_SUFFIXES = (".x", ".y", ".z")
TEXT_SUFFIXES = (".x", ".y", ".z", ".xyz", ".txyz", ".extxyz")


# -- parsing --------------------------------------------------------------------------------
def _lines(path: Path):
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{path}: not a text file") from None
    except OSError as e:
        raise FileFormatError(f"{path}: cannot read ({e.strerror})") from None
    return text.splitlines()


def _number(tok: str, path: Path, lineno: int) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise FileFormatError(f"{path}:{lineno}: cannot read {tok!r} as a number") from None
    if not math.isfinite(v):
        raise FileFormatError(f"{path}:{lineno}: {tok!r} is not a finite number")
    return v


def read_table(path, ncols: int, what: str = "columns") -> np.ndarray:
    """Rows of `ncols` numbers (whitespace-separated) as an (M, ncols) float64 array."""
    path = Path(path)
    rows = []
    for lineno, line in enumerate(_lines(path), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        toks = s.split()
        if len(toks) != ncols:
            raise FileFormatError(f"{path}:{lineno}: expected {ncols} {what}, found {len(toks)}")
        rows.append([_number(t, path, lineno) for t in toks])
    if not rows:
        raise FileFormatError(f"{path}: no particle coordinates")
    return np.array(rows, dtype=np.float64)


def _component_paths(path: Path) -> list[Path]:
    return [path.with_suffix(s) for s in COMPONENT_SUFFIXES]


def read_components(path) -> np.ndarray:
    """Positions from a `.x`/`.y`/`.z` triple (any one of the three paths)."""
    path = Path(path)
    cols = []
    for p in _component_paths(path):
        if not p.exists():
            raise FileFormatError(f"{p}: missing (a .x/.y/.z triple needs all three files)")
        cols.append(read_table(p, 1, "number")[:, 0])
    n = [c.size for c in cols]
    if len(set(n)) != 1:
        names = ", ".join(f"{p.name}: {k}" for p, k in zip(_component_paths(path), n, strict=True))
        raise FileFormatError(f"{path.with_suffix('')}.x/.y/.z: different numbers of values ({names})")
    return np.stack(cols, axis=1)


def _is_extxyz(path: Path) -> bool:
    for line in _lines(path):
        s = line.strip()
        if not s:
            continue
        return bool(re.fullmatch(r"\d+", s))
    return False


def read_stacked(path):
    """`.txyz` rows: (stack numbers (M,) int64, positions (M, 3))."""
    path = Path(path)
    t = read_table(path, 4, "columns (stack, x, y, z)")
    stacks = t[:, 0]
    bad = np.flatnonzero((stacks != np.round(stacks)) | (np.abs(stacks) > 2**53))
    if bad.size:
        raise FileFormatError(f"{path}: stack number {float(stacks[bad[0]]):g} is not an integer")
    return stacks.astype(np.int64), t[:, 1:]


# -- structure assembly ---------------------------------------------------------------------
def estimate_diameter(positions: np.ndarray, box: Box | None = None) -> float:
    """Median nearest-neighbour centre distance (particles of a gel touch their neighbours)."""
    from scipy.spatial import cKDTree

    x = np.asarray(positions, dtype=np.float64)
    if x.shape[0] < 2:
        raise InputError("cannot estimate the particle diameter from fewer than two particles: give one")
    try:
        if box is not None:
            L = box.L
            # Periodic axes wrap; non-periodic axes get a box large enough never to wrap.
            span = np.where(box.periodic, L, 4.0 * (L + np.ptp(x, axis=0) + 1.0))
            xx = np.where(box.periodic, box.wrap(x), x - x.min(axis=0))
            tree = cKDTree(xx, boxsize=span)
        else:
            tree = cKDTree(x)
        dist, _ = tree.query(tree.data, k=2)
    except (ValueError, OverflowError):  # coordinates a k-d tree cannot hold (beyond float range)
        raise InputError("cannot estimate the particle diameter from these coordinates: give one") from None
    d = float(np.median(dist[:, 1]))
    if not math.isfinite(d):
        raise InputError("cannot estimate the particle diameter (coordinates too far apart): give one")
    if not d > 0:
        raise InputError("cannot estimate the particle diameter: particles coincide; give the diameter")
    return d


def make_structure(
    positions: np.ndarray,
    diameter: float | None = None,
    box=None,
    periodic=True,
    radii: np.ndarray | None = None,
    kind: np.ndarray | None = None,
    source: str = "",
) -> Structure:
    """A Structure from bare coordinates (module docstring: diameter and box inference).
    Bad values are InputErrors prefixed with `source`."""
    where = f"{source}: " if source else ""
    try:
        return _make_structure(
            np.asarray(positions, dtype=np.float64), diameter, box, periodic, radii, kind, where
        )
    except InputError as e:
        raise InputError(f"{where}{e}" if where and not str(e).startswith(where) else str(e)) from None


def _make_structure(x, diameter, box, periodic, radii, kind, where: str) -> Structure:
    bx = None
    if box is not None:
        bx = box if isinstance(box, Box) else Box(box, periodic)
    if radii is None:
        if diameter is None:
            d = estimate_diameter(x, bx)
            warnings.warn(
                f"{where}no particle diameter given; estimated {d:.6g} from the median nearest-neighbour "
                f"distance (pass --diameter)",
                stacklevel=4,
            )
        else:
            d = float(diameter)
            if not np.isfinite(d) or d <= 0:
                raise InputError(f"diameter must be positive, got {d:g}")
        r = np.full(x.shape[0], 0.5 * d)
    else:
        r = np.asarray(radii, dtype=np.float64)
        bad = np.flatnonzero(~(np.isfinite(r) & (r > 0)))
        if bad.size:
            raise InputError(
                f"radii must be finite and positive (particle {bad[0]} has {float(r[bad[0]]):g})"
            )
    attrs = {}
    if bx is None:
        rmax = float(np.max(r))
        lo = x.min(axis=0) - rmax
        hi = x.max(axis=0) + rmax
        with np.errstate(over="ignore"):
            span = hi - lo
        if not np.all(np.isfinite(span)):
            raise InputError("coordinates too large for a bounding box in float64: give --box")
        bx = Box(span, periodic)
        x = x - lo
        attrs["origin"] = lo.tolist()
        warnings.warn(
            f"{where}no box given; using the bounding box of the spheres, "
            f"{' x '.join(f'{v:.6g}' for v in bx.lengths)} (pass --box LX LY LZ)",
            stacklevel=4,
        )
    s = Structure(x, r, bx, kind)
    s.attrs.update(attrs)
    if where:
        s.attrs["source"] = where[:-2]
    return s


def read_positions(path) -> np.ndarray:
    """Bare coordinates of a `.x/.y/.z`, `.xyz` or (all stacks of a) `.txyz` file."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in COMPONENT_SUFFIXES:
        return read_components(path)
    if suffix == ".txyz":
        return read_stacked(path)[1]
    if suffix in (".xyz", ".extxyz"):
        if suffix == ".extxyz" or _is_extxyz(path):
            return extxyz.parse(path, _lines(path), _number)[0]
        return read_table(path, 3, "columns (x, y, z)")
    raise FileFormatError(f"{path}: unknown text format {suffix!r} (use {', '.join(TEXT_SUFFIXES)})")


def read(path, diameter: float | None = None, box=None, periodic=True) -> Structure:
    """A Structure from a text file. box: Box or (Lx, Ly, Lz) (periodicity from `periodic`).

    An extended XYZ file carries its own box, periodicity and radii (arguments override them).
    A `.txyz` file gives its first stack (use `read_frames` for all).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".txyz":
        return read_frames(path, diameter, box, periodic)[0]
    if suffix in (".xyz", ".extxyz") and (suffix == ".extxyz" or _is_extxyz(path)):
        x, radii, kind, fbox = extxyz.parse(path, _lines(path), _number)
        if diameter is not None:
            radii = None
        origin = np.zeros(3)
        if box is None and fbox is not None:
            L, per, origin = fbox
            x = x - origin
            box = Box(L, per)
        s = make_structure(x, diameter, box, periodic, radii, kind, str(path))
        if np.any(origin != 0):
            s.attrs["origin"] = origin.tolist()  # written back by extxyz.write
        return s
    return make_structure(read_positions(path), diameter, box, periodic, source=str(path))


def read_frames(path, diameter: float | None = None, box=None, periodic=True) -> list[Structure]:
    """Every stack of a `.txyz` file as a Structure (attrs["stack"]), in increasing stack order.

    The diameter is estimated on the first stack; an inferred box is the bounding box of all
    stacks, so every frame shares one box and one origin. Other formats give one frame.
    """
    path = Path(path)
    if path.suffix.lower() != ".txyz":
        return [read(path, diameter, box, periodic)]
    stacks, x = read_stacked(path)
    try:
        return _frames(path, stacks, x, diameter, box, periodic)
    except InputError as e:
        raise InputError(str(e) if str(e).startswith(f"{path}: ") else f"{path}: {e}") from None


def _frames(path: Path, stacks, x, diameter, box, periodic) -> list[Structure]:
    keys = np.unique(stacks)
    bx = None if box is None else (box if isinstance(box, Box) else Box(box, periodic))
    if diameter is None:
        d = estimate_diameter(x[stacks == keys[0]], bx)
        warnings.warn(
            f"{path}: no particle diameter given; estimated {d:.6g} from the median nearest-neighbour "
            f"distance of stack {keys[0]} (pass --diameter)",
            stacklevel=3,
        )
    else:
        d = float(diameter)
        if not np.isfinite(d) or d <= 0:
            raise InputError(f"diameter must be positive, got {d:g}")
    origin = np.zeros(3)
    if bx is None:
        lo = x.min(axis=0) - 0.5 * d
        with np.errstate(over="ignore"):
            span = x.max(axis=0) + 0.5 * d - lo
        if not np.all(np.isfinite(span)):
            raise InputError("coordinates too large for a bounding box in float64: give --box")
        bx = Box(span, periodic)
        origin = lo
        warnings.warn(
            f"{path}: no box given; using the bounding box of the spheres of all stacks, "
            f"{' x '.join(f'{v:.6g}' for v in bx.lengths)} (pass --box LX LY LZ)",
            stacklevel=3,
        )
    frames = []
    for k in keys:
        s = make_structure(x[stacks == k] - origin, d, bx, periodic, source=str(path))
        s.attrs["stack"] = int(k)
        if origin.any():
            s.attrs["origin"] = origin.tolist()
        frames.append(s)
    return frames


# -- writing --------------------------------------------------------------------------------
def _fmt(v: float) -> str:
    return repr(float(v))


def write_xyz(path, positions) -> Path:
    """Tab-separated x, y, z per line (thesis `.xyz`)."""
    path = Path(path)
    x = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        for row in x:
            f.write("\t".join(_fmt(v) for v in row) + "\n")
    return path


def write_components(path, positions) -> list[Path]:
    """`.x`, `.y`, `.z` files with the stem of `path`."""
    path = Path(path)
    x = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    out = []
    for a, p in enumerate(_component_paths(path)):
        with atomic_path(p) as tmp, open(tmp, "w") as f:
            for v in x[:, a]:
                f.write(_fmt(v) + "\n")
        out.append(p)
    return out


def write_frames(path, frames, stacks=None) -> Path:
    """Stacked `.txyz`: frames are Structures or (N, 3) arrays; stacks default to 0, 1, ..."""
    path = Path(path)
    stacks = list(range(len(frames))) if stacks is None else [int(s) for s in stacks]
    if len(stacks) != len(frames):
        raise InputError("write_frames: one stack number per frame")
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        for k, fr in zip(stacks, frames, strict=True):
            x = fr.positions if isinstance(fr, Structure) else np.asarray(fr, dtype=np.float64).reshape(-1, 3)
            for row in x:
                f.write(f"{k}\t" + "\t".join(_fmt(v) for v in row) + "\n")
    return path


def write(path, structure: Structure, **kw) -> Path | list[Path]:
    """Write a Structure in the format given by the suffix (.x/.y/.z, .xyz, .txyz, .extxyz).

    The thesis formats keep positions only (no radii, box or kinds): use `.extxyz` or HDF5 to
    keep them.
    """
    if kw:
        raise InputError(f"text formats take no options ({', '.join(kw)})")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in COMPONENT_SUFFIXES:
        return write_components(path, structure.positions)
    if suffix == ".xyz":
        return write_xyz(path, structure.positions)
    if suffix == ".txyz":
        return write_frames(path, [structure], [structure.attrs.get("stack", 0)])
    if suffix == ".extxyz":
        return extxyz.write(path, structure)
    raise FileFormatError(f"{path}: unknown output format {suffix!r} (use .h5, {', '.join(TEXT_SUFFIXES)})")
