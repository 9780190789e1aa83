"""Extended XYZ (OVITO, ASE): box with its origin, periodicity, radii and particle kinds.

Written (`write`)::

    N
    Lattice="Lx 0 0 0 Ly 0 0 0 Lz" Origin="ox oy oz" pbc="T T T" units="m" d0=5e-07
    Properties=species:S:1:pos:R:3:radius:R:1:kind:I:1:kind_name:S:1
    X  x y z  r  kind  kind_name                         (one line per particle)

- Positions are written in the frame of the file the structure came from: x + origin, with
  the box corner at `Origin` (`structure.attrs["origin"]`, zero for generated structures).
- Kinds: every particle has the species "X", the one symbol both readers take for "no
  element" (ASE: a dummy atom; OVITO: a type named X). The kind is the integer column `kind`
  (0 structure, 1 void, 2 wall) with its name in `kind_name`. Element symbols would be read
  as real elements (S/V/W as sulfur, vanadium, tungsten), and ASE rejects any other name.
- units="m" (SI) or units="d0" (lengths in particle diameters d0, given in metres as `d0`):
  OVITO's analysis modifiers take a cell of ~5e-17 m^3 for degenerate, so analyses in OVITO
  need `units="diameter"`. Bonds cannot be stored here: see `warpgel.io.lammps`.

Read (`parse`): the format above and the earlier warpgel one (species S/V/W, shifted
positions with Origin="0 0 0"), any Properties order; lengths come back in metres.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError
from ..structure import KIND_NAMES, STRUCTURE, VOID, WALL, Structure
from .atomic import atomic_path

UNITS = ("si", "diameter")
PROPERTIES = "species:S:1:pos:R:3:radius:R:1:kind:I:1:kind_name:S:1"
_SPECIES_KIND = {"S": STRUCTURE, "V": VOID, "W": WALL, **{v: k for k, v in KIND_NAMES.items()}}


def _fmt(v: float) -> str:
    return repr(float(v))


def check_units(units: str) -> str:
    if units not in UNITS:
        raise InputError(f"unknown length units {units!r}: choose from {', '.join(UNITS)}")
    return units


def reference_diameter(structure: Structure) -> float:
    """d0 [m]: twice the mean radius of the structure particles (of all, if there are none)."""
    r = structure.radii[structure.kind == STRUCTURE]
    return float(2.0 * np.mean(r if r.size else structure.radii))


def length_scale(structure: Structure, units: str, d0: float | None = None) -> tuple[float, float]:
    """(metres per written length unit, d0 [m]) for units "si" or "diameter"."""
    check_units(units)
    d0 = reference_diameter(structure) if d0 is None else float(d0)
    if not np.isfinite(d0) or d0 <= 0:
        raise InputError(f"the reference diameter d0 must be positive, got {d0!r}")
    return (1.0 if units == "si" else d0), d0


def origin_of(structure: Structure) -> np.ndarray:
    return np.asarray(structure.attrs.get("origin", np.zeros(3)), dtype=np.float64).reshape(3)


def write(path, structure: Structure, units: str = "si", d0: float | None = None) -> Path:
    """Extended XYZ of `structure` (module docstring); d0 defaults to `reference_diameter`."""
    path = Path(path)
    unit, d0 = length_scale(structure, units, d0)
    L = structure.box.L / unit
    origin = origin_of(structure) / unit
    x = (structure.positions + origin_of(structure)) / unit
    r = structure.radii / unit
    lattice = " ".join(_fmt(v) for v in np.diag(L).ravel())
    pbc = " ".join("T" if p else "F" for p in structure.box.periodic)
    comment = (
        f'Lattice="{lattice}" Origin="{" ".join(_fmt(v) for v in origin)}" pbc="{pbc}" '
        f'units="{"m" if units == "si" else "d0"}" d0={_fmt(d0)} Properties={PROPERTIES}'
    )
    names = np.array([KIND_NAMES[k] for k in range(3)])[structure.kind]
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write(f"{structure.n}\n{comment}\n")
        for row, ri, k, name in zip(x, r, structure.kind, names, strict=True):
            f.write("X " + " ".join(_fmt(v) for v in row) + f" {_fmt(ri)} {int(k)} {name}\n")
    return path


_SCALAR_COLUMNS = ("species", "radius", "kind", "kind_name")


def _columns(props: str, path: Path, lineno: int) -> tuple[dict[str, tuple[int, int, str]], int]:
    fields = props.split(":")
    if len(fields) % 3:
        raise FileFormatError(f"{path}:{lineno}: malformed Properties={props!r}")
    cols: dict[str, tuple[int, int, str]] = {}
    c = 0
    for name, typ, cnt in zip(fields[0::3], fields[1::3], fields[2::3], strict=True):
        try:
            m = int(cnt)
        except ValueError:
            m = 0
        if not 1 <= m <= 1000:
            raise FileFormatError(f"{path}:{lineno}: malformed Properties={props!r} ({name} count {cnt!r})")
        if name.lower() in _SCALAR_COLUMNS and m != 1:
            raise FileFormatError(f"{path}:{lineno}: Properties column {name} must have 1 value, has {m}")
        cols[name.lower()] = (c, m, typ.upper())
        c += m
    if "pos" not in cols or cols["pos"][1] != 3:
        raise FileFormatError(f"{path}:{lineno}: Properties has no pos:R:3 column")
    return cols, c


def _header(lines: list[str], path: Path) -> tuple[int, int, dict[str, str]]:
    """(first line index, particle count, comment-line key -> value)."""
    k = 0
    while k < len(lines) and not lines[k].strip():
        k += 1
    if k >= len(lines):
        raise FileFormatError(f"{path}: no particle coordinates")
    try:
        n = int(lines[k].strip())
    except ValueError:
        raise FileFormatError(f"{path}:{k + 1}: expected the particle count") from None
    if n < 1:
        raise FileFormatError(f"{path}:{k + 1}: the particle count must be at least 1, got {n}")
    if k + 1 >= len(lines):
        raise FileFormatError(f"{path}:{k + 2}: missing comment line")
    info = {
        key.lower(): q if q else u for key, q, u in re.findall(r'(\w+)=(?:"([^"]*)"|(\S+))', lines[k + 1])
    }
    return k, n, info


def _box(info: dict, path: Path, lineno: int):
    """(L, periodic, origin) of the Lattice, pbc and Origin keys; finite values only."""
    try:
        lat = np.array([float(v) for v in info["lattice"].split()]).reshape(3, 3)
    except ValueError:
        raise FileFormatError(f"{path}:{lineno}: malformed Lattice (9 numbers expected)") from None
    try:
        origin = np.array([float(v) for v in info.get("origin", "0 0 0").split()]).reshape(3)
    except ValueError:
        raise FileFormatError(f"{path}:{lineno}: malformed Origin (3 numbers expected)") from None
    if not np.all(np.isfinite(lat)):
        raise FileFormatError(f"{path}:{lineno}: Lattice holds a non-finite number")
    if not np.all(np.isfinite(origin)):
        raise FileFormatError(f"{path}:{lineno}: Origin holds a non-finite number")
    if np.any(np.abs(lat - np.diag(np.diag(lat))) > 1e-12 * np.abs(lat).max()):
        raise FileFormatError(f"{path}:{lineno}: only orthorhombic (diagonal) lattices are supported")
    L = np.diag(lat)
    if np.any(L <= 0):
        raise FileFormatError(f"{path}:{lineno}: Lattice edges must be positive, got {' '.join(map(str, L))}")
    pbc = info.get("pbc", "T T T").split()
    periodic = [v.upper() in ("T", "TRUE", "1") for v in pbc] if len(pbc) == 3 else True
    return L, periodic, origin


def _unit(info: dict, path: Path, lineno: int, number) -> float:
    """Metres per length unit of the file: 1, or d0 for units="d0"."""
    if info.get("units", "m").lower() not in ("d0", "diameter"):
        return 1.0
    if "d0" not in info:
        raise FileFormatError(f'{path}:{lineno}: units="d0" needs d0=<particle diameter in m>')
    d0 = number(info["d0"], path, lineno)
    if d0 <= 0:
        raise FileFormatError(f"{path}:{lineno}: d0 must be a positive diameter in m, got {d0:g}")
    return d0


def _kinds(tokens, path: Path) -> np.ndarray:
    out = []
    for lineno, tok in tokens:
        try:
            v = float(tok)
        except ValueError:
            v = float("nan")
        if v not in (STRUCTURE, VOID, WALL):
            raise FileFormatError(f"{path}:{lineno}: kind {tok!r} is not 0, 1 or 2")
        out.append(int(v))
    return np.array(out, dtype=np.int8)


def parse(path, lines: list[str], number):
    """(positions, radii or None, kinds or None, (L, periodic, origin) or None), lengths in m.

    lines: the file's lines; number(token, path, lineno) parses one number.
    """
    path = Path(path)
    k, n, info = _header(lines, path)
    cols, width = _columns(info.get("properties", "species:S:1:pos:R:3"), path, k + 2)
    body = []
    for lineno in range(k + 3, k + 3 + n):
        if lineno - 1 >= len(lines):
            raise FileFormatError(f"{path}:{lineno}: file ends after {lineno - k - 3} of {n} particles")
        toks = lines[lineno - 1].split()
        if len(toks) != width:
            raise FileFormatError(f"{path}:{lineno}: expected {width} columns, found {len(toks)}")
        body.append((lineno, toks))
    unit = _unit(info, path, k + 2, number)
    p0 = cols["pos"][0]
    x = np.array([[number(t, path, ln) for t in toks[p0 : p0 + 3]] for ln, toks in body]) * unit
    radii = None
    if "radius" in cols:
        r0 = cols["radius"][0]
        radii = np.array([number(toks[r0], path, ln) for ln, toks in body]) * unit
    kind = None
    if "kind" in cols:
        c0 = cols["kind"][0]
        kind = _kinds([(ln, toks[c0]) for ln, toks in body], path)
    elif "species" in cols:
        s0 = cols["species"][0]
        kind = np.array([_SPECIES_KIND.get(toks[s0], STRUCTURE) for _, toks in body], dtype=np.int8)
    box = None
    if "lattice" in info:
        L, periodic, origin = _box(info, path, k + 2)
        box = (L * unit, periodic, origin * unit)
    return x, radii, kind, box
