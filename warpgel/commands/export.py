"""`warpgel export IN -o OUT.extxyz [--units si|diameter]`: a structure for OVITO and ASE.

Writes OUT.extxyz (extended XYZ: box with origin, periodicity, radii, kinds;
`warpgel.io.extxyz`) and, when the structure has bonds, OUT.data (LAMMPS data file, atom
style bpm/sphere, with the bonds; `warpgel.io.lammps`), which OVITO opens with its bond
topology. `-o OUT.data` writes the LAMMPS file alone. `--units diameter` writes lengths in
particle diameters d0: OVITO's analysis modifiers refuse the ~1e-17 m^3 cells of SI files.
IN is a run file (.h5; `--snapshot K` takes /snapshots/K, e.g. a VEM state with its voids)
or any structure file warpgel reads.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError


def register(sub):
    from ..cli import add_common
    from ..io.paths import path_arg

    p = sub.add_parser(
        "export", help="write a structure for OVITO / ASE (extended XYZ + LAMMPS data with bonds)"
    )
    p.add_argument("input", type=path_arg, help="run file (.h5) or another structure file")
    p.add_argument(
        "-o", "--output", type=path_arg, required=True, help="OUT.extxyz (bonds to OUT.data) or OUT.data"
    )
    p.add_argument(
        "--units", default="si", help="si (metres, default) or diameter (lengths in d0, for OVITO)"
    )
    p.add_argument("--snapshot", default=None, help="export /snapshots/<K> of the run file")
    add_common(p)
    p.set_defaults(func=run)


def load(path: Path, snapshot: str | None):
    """(Structure, densities per kind or None) of the input."""
    from ..io import hdf5
    from ..io import read as read_any
    from ..structure import Structure

    if not path.exists():
        raise InputError(f"{path}: no such file")
    if path.suffix.lower() not in (".h5", ".hdf5"):
        if snapshot is not None:
            raise InputError("--snapshot needs a run file (.h5)")
        return read_any(path), None
    d = hdf5.read(path)
    s, params = d["structure"], d["params"] or {}
    if snapshot is not None:
        snaps = d["snapshots"]
        key = next((k for k in snaps if k == snapshot or k.lstrip("0") == snapshot.lstrip("0")), None)
        if key is None:
            have = f"{len(snaps)}: {', '.join(list(snaps)[:5])}{', ...' if len(snaps) > 5 else ''}"
            raise InputError(f"{path}: no snapshot {snapshot!r} (it has {have if snaps else 'none'})")
        g = snaps[key]
        if "positions" not in g:
            raise InputError(f"{path}: snapshot {key!r} has no positions")
        try:
            s = Structure(g["positions"], g.get("radii", s.radii), s.box, g.get("kind"))
        except (ValueError, TypeError) as e:  # InputError, or arrays whose lengths disagree
            raise InputError(f"{path}: snapshot {key!r}: {e}") from None
    rho = None
    if "rho_s" in params:
        rs = float(params["rho_s"])
        rho = {0: rs, 1: float(params.get("rho_v") or rs), 2: rs}
    return s, rho


def run(args) -> int:
    from ..io import extxyz, lammps
    from ..io.atomic import Outputs
    from ..io.paths import Output, check_outputs, input_file

    units = extxyz.check_units(args.units)
    out = args.output
    suffix = out.suffix.lower()
    if suffix not in (".extxyz", ".data"):
        raise InputError(f"{out}: export writes .extxyz (plus .data with the bonds) or .data")
    inp = input_file(args.input, "structure file")
    check_outputs([Output(out, "-o", "text")], [inp])
    s, rho = load(inp, args.snapshot)
    targets = [out] if suffix == ".extxyz" else []
    if suffix == ".data" or len(s.bonds):
        targets.append(out.with_suffix(".data"))
    check_outputs([Output(p, "-o", "text") for p in targets], [inp])
    with Outputs(targets) as staged:
        for p in targets:
            if p.suffix.lower() == ".extxyz":
                extxyz.write(staged.temp(p), s, units)
            else:
                lammps.write_data(staged.temp(p), s, units, density=rho)
    written = targets
    d0 = extxyz.reference_diameter(s)
    for p in written:
        print(p)
    print(f"{s.n} particles, {len(s.bonds)} bonds; lengths in {'m' if units == 'si' else f'd0 = {d0:.6g} m'}")
    if units == "si":
        print("warpgel: note: for OVITO's analysis modifiers export with --units diameter", file=sys.stderr)
    return 0
