"""The rheometer set-up of thesis Fig. 8.2 built from a periodic bonded structure.

Construction (cut at z = 0, docs/mechanics.md "Plates"): the periodic box [0, Lx) x [0, Ly)
x [0, Lz) stays the sample, whole. Its periodic images across the z faces supply the plates:

    lower plate = the top slab  (z >= Lz - t) shifted by -Lz   (kind WALL)
    upper plate = the bottom slab (z < t)   shifted by +Lz     (kind WALL)

A bond (i, j) that crossed the z face (i near z = 0, j near Lz) becomes the two bonds
(i, j_lower) and (j, i_upper), each to the image that i and j had met across the face; all
other bonds are kept; bonds inside a plate are dropped (plate particles are prescribed and
move rigidly, such a bond never changes). Every sample particle keeps every neighbour it had
in the periodic box, at the same distance, so a perfect lattice stays perfect across the cut.
The result lives in a box periodic in x and y and closed in z.

Plate thickness t = layers x layer_thickness, default 3 x one particle diameter (2 r_max):
"three particle layers" of the thesis, one diameter per layer of a disordered packing. A plate
is complete (holds every particle that can touch or be bonded to the sample) as soon as
t >= the longest bond's z span; the default leaves three times that.

Sample height h (the gap of gamma = u / h): the distance between the two plate surfaces, each
surface at the mean height of the plate ends of the sample-plate bonds. Because both plates
are images of the same crossing bonds, h = Lz + <dz>, the box height plus the mean z span of
the bonds that crossed the face. For a lattice it is the distance between the centres of the
two plate layers bonded to the sample, the height over which an affine field goes from 0 to u.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ..box import Box
from ..errors import InputError
from ..structure import STRUCTURE, VOID, WALL, Structure


@dataclass(frozen=True)
class Rheometer:
    """A sample between two bonded particle plates (all lengths in m, SI).

    structure: particles in a box periodic in x, y and closed in z (sample kind 0, plates
    kind WALL); lower, upper, sample: (N,) masks; source: (N,) index of the particle of the
    periodic input each particle is (a copy of); z_lower, z_upper: plate surface heights;
    h: sample height z_upper - z_lower; area: plate area Lx Ly [m^2]; sample_volume: volume
    of the sample, the input box Lx Ly Lz [m^3]; thickness: plate thickness t; n_crossing:
    bonds that crossed the z face (each became two sample-plate bonds).
    """

    structure: Structure
    lower: np.ndarray
    upper: np.ndarray
    sample: np.ndarray
    source: np.ndarray
    z_lower: float
    z_upper: float
    h: float
    area: float
    sample_volume: float
    thickness: float
    n_crossing: int

    @property
    def groups(self) -> np.ndarray:
        """(N,) labels: 0 sample, 1 lower plate, 2 upper plate."""
        g = np.zeros(self.structure.n, dtype=np.int32)
        g[self.lower] = 1
        g[self.upper] = 2
        return g

    def model_for(self, model):
        """A copy of a ContactModel whose per-particle fields also cover the plates: a
        {kind: value} dict without a WALL entry gives the plates the structure's value; an
        (N_input,) array is mapped through `source` (a plate particle keeps its original's)."""
        m = copy.deepcopy(model)
        n_in = int(self.source.max()) + 1
        for name in ("kn", "ks", "density"):
            v = getattr(m, name)
            if isinstance(v, dict):
                if WALL not in v and int(WALL) not in v:
                    v = dict(v)
                    v[WALL] = v[STRUCTURE] if STRUCTURE in v else v[int(STRUCTURE)]
                setattr(m, name, v)
            elif np.ndim(v) == 1 and len(v) == n_in:
                setattr(m, name, np.asarray(v, dtype=np.float64)[self.source])
        return m


def plate_thickness(structure: Structure, layers: int = 3, layer_thickness: float | None = None) -> float:
    """Plate thickness t = layers * layer_thickness [m] (default one diameter 2 r_max per layer)."""
    rmax = float(structure.radii.max())
    return int(layers) * (2.0 * rmax if layer_thickness is None else float(layer_thickness))


def check_height(structure: Structure, layers: int = 3, layer_thickness: float | None = None) -> float:
    """The plate thickness t, after checking that the box is tall enough for two plates
    (Lz >= 2 t: no particle is copied into both plates); one-line InputError otherwise."""
    t = plate_thickness(structure, layers, layer_thickness)
    lz = float(structure.box.lengths[2])
    if lz < 2 * t:
        raise InputError(
            f"box height Lz = {lz:.4g} m is too thin for two plates of {layers} layers (t = {t:.4g} m each) "
            f"and a sample: needs Lz >= 2 t = {2 * t:.4g} m"
        )
    return t


def _check_input(s: Structure, layers: int) -> None:
    if not isinstance(s, Structure):
        raise InputError("the rheometer needs a warpgel.Structure")
    if not all(s.box.periodic):
        raise InputError(
            "the rheometer is cut from a periodic structure: the input box must be periodic in x, y and z"
        )
    if np.any(s.kind == VOID):
        raise InputError(
            f"{int(np.sum(s.kind == VOID))} void particles left: delete voids before mechanical tests"
        )
    if np.any(s.kind == WALL):
        raise InputError("the input already has wall particles (kind 2): give the periodic sample")
    if s.bonds is None or len(s.bonds) == 0:
        raise InputError(
            "the structure has no bonds: install bonds (warpgel.mechanics.prepare) before mechanical tests"
        )
    if int(layers) < 1:
        raise InputError(f"plates need at least one layer, got {layers}")


def build_rheometer(
    structure: Structure,
    *,
    layers: int = 3,
    layer_thickness: float | None = None,
    margin: float | None = None,
) -> Rheometer:
    """Cut a periodic bonded structure at z = 0 and add its images as plates (module docstring).

    layers, layer_thickness [m]: plate thickness t = layers * layer_thickness (default one
    particle diameter 2 r_max per layer); margin [m]: free space between each plate and the
    closed box face (default r_max). Needs Lz >= 2 t, so that no particle is copied into both
    plates, and every crossing bond spans less than t in z.
    """
    _check_input(structure, layers)
    x = structure.positions
    r = structure.radii
    lx, ly, lz = structure.box.lengths
    rmax = float(r.max())
    t = plate_thickness(structure, layers, layer_thickness)
    gap = rmax if margin is None else float(margin)
    if not (t > 0 and np.isfinite(t) and gap >= 0):
        raise InputError(f"plate thickness must be > 0 and margin >= 0, got {t} and {gap}")
    check_height(structure, layers, layer_thickness)
    n = structure.n
    z = x[:, 2]
    top = np.flatnonzero(z >= lz - t)  # copied below the sample: the lower plate
    bottom = np.flatnonzero(z < t)  # copied above the sample: the upper plate
    lower_id = -np.ones(n, dtype=np.int64)
    upper_id = -np.ones(n, dtype=np.int64)
    lower_id[top] = n + np.arange(top.size)
    upper_id[bottom] = n + top.size + np.arange(bottom.size)
    shift = np.array([0.0, 0.0, lz])
    pos = np.concatenate([x, x[top] - shift, x[bottom] + shift])
    pos[:, 2] += t + gap
    source = np.concatenate([np.arange(n), top, bottom])
    kind = np.concatenate([structure.kind, np.full(top.size + bottom.size, WALL, dtype=np.int8)])
    bonds, lo_ends, up_ends = _split_bonds(structure.bonds, z, lz, lower_id, upper_id, t)
    box = Box((lx, ly, lz + 2 * (t + gap)), periodic=(True, True, False))
    out = Structure(pos, r[source], box, kind, bonds, dict(structure.attrs))
    z_lower = float(pos[lo_ends, 2].mean())
    z_upper = float(pos[up_ends, 2].mean())
    lower = np.zeros(len(pos), dtype=bool)
    upper = np.zeros(len(pos), dtype=bool)
    lower[n : n + top.size] = True
    upper[n + top.size :] = True
    return Rheometer(
        structure=out,
        lower=lower,
        upper=upper,
        sample=~(lower | upper),
        source=source,
        z_lower=z_lower,
        z_upper=z_upper,
        h=z_upper - z_lower,
        area=lx * ly,
        sample_volume=lx * ly * lz,
        thickness=t,
        n_crossing=len(lo_ends),
    )


def _split_bonds(bonds, z, lz, lower_id, upper_id, t):
    """Sample bonds kept; each bond across the z face -> (bottom end, lower-plate image of the
    top end) and (top end, upper-plate image of the bottom end). Returns the bond list and the
    plate ends of the sample-plate bonds (lower, upper)."""
    b = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    dz = z[b[:, 1]] - z[b[:, 0]]
    cross = np.abs(dz) > 0.5 * lz
    if not np.any(cross):
        raise InputError(
            "no bond crosses the z face: the structure does not span the box in z, no plate would hold it"
        )
    c = b[cross]
    first_low = z[c[:, 0]] < z[c[:, 1]]
    lo = np.where(first_low, c[:, 0], c[:, 1])  # end near z = 0
    hi = np.where(first_low, c[:, 1], c[:, 0])  # end near z = Lz
    lo_img = lower_id[hi]
    up_img = upper_id[lo]
    if np.any(lo_img < 0) or np.any(up_img < 0):
        span = float(np.max(z[lo] + lz - z[hi]))
        raise InputError(
            f"a bond across the z face spans {span:.4g} m in z, more than the plate thickness {t:.4g} m: "
            "use thicker plates (layers / layer_thickness)"
        )
    new = np.concatenate([b[~cross], np.stack([lo, lo_img], 1), np.stack([hi, up_img], 1)])
    return np.sort(new, axis=1).astype(np.int32), lo_img, up_img
