"""The structure a mechanical test starts from: read, checked, optionally prepared.

Input: any file the analysis reads (warpgel analyze): an HDF5 run file (box, radii, kinds
and bonds from the file) or a text format (.xyz, .x/.y/.z, .txyz: its first stack, .extxyz),
read by the same readers (warpgel.io). Text files carry no bonds (use the preparation) and,
except extended XYZ, no box: give `box`, else the bounding box of the spheres is used (with
a warning; a periodic sample needs the true box).

Checks, each a one-line InputError before anything runs: the box is periodic in x, y and z
(the rheometer is cut from a periodic sample); no wall particles; no void particles left
unless the preparation deletes them; bonds present unless the preparation installs them;
the box tall enough for two plates of `layers` diameters (Lz >= 2 t).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError
from ..structure import VOID, WALL, Structure
from .plates import check_height

HDF5 = (".h5", ".hdf5")


def load_structure(path, box=None, diameter: float | None = None) -> Structure:
    """The structure of a run file or text file (module docstring); box [m], diameter [m]."""
    from ..box import Box
    from ..io import read_structure
    from ..io import text as tio

    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if path.is_dir():
        raise InputError(f"{path}: is a folder, not a structure file")
    suffix = path.suffix.lower()
    if suffix in HDF5:
        s = read_structure(path)
        if box is not None:
            s = Structure(s.positions, s.radii, Box(box, s.box.periodic), s.kind, s.bonds, dict(s.attrs))
    elif suffix in tio.TEXT_SUFFIXES:
        s = tio.read(path, diameter, None if box is None else Box(box, True), True)
    else:
        raise FileFormatError(f"{path}: unknown format {suffix!r} (use .h5, {', '.join(tio.TEXT_SUFFIXES)})")
    s.attrs.setdefault("source", str(path))
    return s


def check_sample(structure: Structure, *, prepare: bool, layers: int) -> int:
    """Check a periodic sample for the rheometer (module docstring); returns the number of
    void particles (deleted by the preparation)."""
    s = structure
    if not all(s.box.periodic):
        raise InputError(
            "the rheometer is cut from a periodic structure: the input box must be periodic in x, y and z"
        )
    if np.any(s.kind == WALL):
        raise InputError("the input already has wall particles (kind 2): give the periodic sample")
    voids = int(np.sum(s.kind == VOID))
    if voids == s.n:
        raise InputError("the structure holds only void particles: nothing to test")
    if voids and not prepare:
        raise InputError(
            f"{voids} void particles left in the structure: delete them first (prepare = true, "
            "--prepare, deletes voids)"
        )
    if not prepare and (s.bonds is None or len(s.bonds) == 0):
        raise InputError(
            "the structure has no bonds: the mechanical tests need a bonded structure (prepare = true, "
            "--prepare, bonds neighbours within eps)"
        )
    check_height(s.select(s.kind != VOID) if voids else s, layers)
    return voids


def prepared_sample(structure: Structure, config) -> tuple[Structure, dict]:
    """The sample as tested and a summary of what was done to it: voids deleted (with a
    warning), and with config.prepare the preparation of thesis sec. 8.2.2
    (warpgel.mechanics.prepare). config: a MechanicsParams."""
    from .prepare import prepare

    voids = check_sample(structure, prepare=config.prepare, layers=config.layers)
    summary = {"prepared": int(bool(config.prepare)), "voids_deleted": voids}
    if not config.prepare:
        return structure, summary
    if voids:
        warnings.warn(
            f"{structure.attrs.get('source', 'input')}: {voids} void particles deleted before the "
            "preparation (they are no part of the gel)",
            stacklevel=3,
        )
    prep = prepare(
        structure,
        config.contact_model(),
        eps=config.eps,
        overlap=config.prepare_overlap,
        max_steps=config.prepare_steps,
        device=config.device,
    )
    summary.update(
        n_bonds_prepared=prep.n_bonds,
        prepare_steps=int(prep.relax.steps),
        prepare_reason=str(prep.relax.reason),
        strain_energy_before=prep.strain_energy_before,
        strain_energy_after=prep.strain_energy_after,
        max_overlap_before=prep.max_overlap_before,
        max_overlap_after=prep.max_overlap_after,
    )
    return prep.structure, summary
