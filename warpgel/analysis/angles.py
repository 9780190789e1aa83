"""Bond angle distribution (thesis eqs. A.2, A.3) and dihedral angle distribution (sec. 4.2.2).

Bond angles: every particle c with contacts a and b forms a triplet (a, c, b). Its bond angle
is theta_B = 2 arcsin(r_ab / (2 d0)) (eq. A.2), r_ab the distance between a and b, i.e. the
angle at c for bonds of length d0. The distribution (eq. A.3)

    p(theta_B + dtheta/2) = dN(theta_B, theta_B + dtheta) / (3 / (2 pi) dtheta N_t)

is normalised to 1 for bond angles spread uniformly over [pi/3, pi] (N_t triplets in all).

Dihedral angles: for a configuration (contacting pair) with two or more common neighbours,
each pair of common neighbours k, m at distance r spans a generalised tetrahedron with
dihedral angle xi = 2 arcsin(r / (sqrt(3) d0)): the angle about the pair axis between the
triangles (i, j, k) and (i, j, m), exact when all five contacts have length d0. Every pair of
common neighbours of every configuration counts once (an unordered, permutation-free choice
of the thesis' "one triangle and the triangles formed with each other common neighbour").
Peaks: 70.5 deg (regular tetrahedron, r = d0), 109.5 deg (square, r = sqrt(2) d0), 141 deg
(two tetrahedra sharing a face, r = sqrt(8/3) d0), 180 deg (planar rhombus, r = sqrt(3) d0).
p(xi) is the absolute number of tetrahedra per bin, as in the thesis (Fig. 4.7).

Angles are reported in degrees (bin centres); arguments of arcsin are clipped to 1.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..structure import Structure
from .common_neighbors import common_neighbor_pairs, triangles
from .neighbors import ContactMethod, Pairs, mean_diameter


def _bins(resolution: float) -> int:
    if not np.isfinite(resolution) or resolution <= 0 or resolution > 180:
        raise InputError(f"angular resolution must lie in (0, 180] degrees, got {resolution!r}")
    return max(1, int(round(180.0 / resolution)))


def _histogram(angles_deg: np.ndarray, nb: int) -> np.ndarray:
    width = 180.0 / nb
    k = np.clip(np.floor(angles_deg / width).astype(np.int64), 0, nb - 1)
    return np.bincount(k, minlength=nb)


def triplet_edges(c: Pairs):
    """All triplets as pairs (e, f), e < f, of directed edges leaving the same particle."""
    D = c.directed
    if len(D) < 2:
        z = np.zeros(0, dtype=np.int64)
        return z, z
    zmax = int(np.diff(D.ptr).max())
    idx = np.arange(len(D), dtype=np.int64)
    ea, fa = [], []
    for o in range(1, zmax):
        e, f = idx[:-o], idx[o:]
        same = D.src[e] == D.src[f]
        ea.append(e[same])
        fa.append(f[same])
    if not ea:
        z = np.zeros(0, dtype=np.int64)
        return z, z
    return np.concatenate(ea), np.concatenate(fa)


class BondAngles(ContactMethod):
    """Bond angle distribution p(theta_B), eqs. (A.2), (A.3).

    resolution: bin width in degrees (default 1). chord: True uses eq. (A.2) with the distance
    of the outer particles (thesis definition); False uses the exact angle between the bonds.
    Results: `theta` (bin centres, deg), `p`, `counts`, `n_triplets`, `angles` (per triplet, deg).
    """

    key = "bond_angles"

    def __init__(
        self,
        tolerance: float = 0.01,
        diameter: float | None = None,
        resolution: float = 1.0,
        chord: bool = True,
        device: str = "auto",
    ):
        super().__init__(tolerance, diameter, device)
        self.nbins = _bins(resolution)
        self.chord = bool(chord)

    def compute(self, structure: Structure, contacts: Pairs | None = None) -> BondAngles:
        c = self._contacts(structure, contacts)
        D = c.directed
        e, f = triplet_edges(c)
        va, vb = D.vec[e], D.vec[f]
        if self.chord:
            d0 = mean_diameter(structure, self.diameter)
            r = np.linalg.norm(vb - va, axis=1)
            theta = 2.0 * np.arcsin(np.minimum(r / (2.0 * d0), 1.0))
        else:
            cos = np.einsum("ij,ij->i", va, vb) / (np.linalg.norm(va, axis=1) * np.linalg.norm(vb, axis=1))
            theta = np.arccos(np.clip(cos, -1.0, 1.0))
        self._angles = np.degrees(theta)
        self._counts = _histogram(self._angles, self.nbins)
        self._computed = True
        return self

    @property
    def angles(self) -> np.ndarray:
        self._check()
        return self._angles.copy()

    @property
    def n_triplets(self) -> int:
        self._check()
        return int(self._angles.size)

    @property
    def counts(self) -> np.ndarray:
        self._check()
        return self._counts.copy()

    @property
    def theta(self) -> np.ndarray:
        """Bin centres [deg]."""
        w = 180.0 / self.nbins
        return (np.arange(self.nbins) + 0.5) * w

    @property
    def p(self) -> np.ndarray:
        """Eq. (A.3): 1 for a uniform distribution over [60, 180] deg."""
        self._check()
        nt = self.n_triplets
        if nt == 0:
            return np.zeros(self.nbins)
        dtheta = np.pi / self.nbins
        return self._counts / (3.0 / (2.0 * np.pi) * dtheta * nt)

    def report(self) -> dict:
        return {
            "theta": [float(v) for v in self.theta],
            "p": [float(v) for v in self.p],
            "n_triplets": self.n_triplets,
            "units": "theta in degrees",
        }


class DihedralAngles(ContactMethod):
    """Dihedral angle distribution between common neighbours (sec. 4.2.2, module docstring).

    resolution: bin width in degrees (default 1). Results: `xi` (bin centres, deg), `p`
    (number of generalised tetrahedra per bin), `angles` (per tetrahedron, deg), `n_tetrahedra`.
    """

    key = "dihedral_angles"

    def __init__(
        self,
        tolerance: float = 0.01,
        diameter: float | None = None,
        resolution: float = 1.0,
        device: str = "auto",
    ):
        super().__init__(tolerance, diameter, device)
        self.nbins = _bins(resolution)

    def compute(self, structure: Structure, contacts: Pairs | None = None) -> DihedralAngles:
        c = self._contacts(structure, contacts)
        D = c.directed
        t = triangles(c)
        a, b = common_neighbor_pairs(t)
        # Both vectors start at particle i of the configuration: r = |x_m - x_k| (minimum image).
        r = np.linalg.norm(D.vec[t.edge_ik[b]] - D.vec[t.edge_ik[a]], axis=1)
        d0 = mean_diameter(structure, self.diameter)
        self._angles = np.degrees(2.0 * np.arcsin(np.minimum(r / (np.sqrt(3.0) * d0), 1.0)))
        self._counts = _histogram(self._angles, self.nbins)
        self._computed = True
        return self

    @property
    def angles(self) -> np.ndarray:
        self._check()
        return self._angles.copy()

    @property
    def n_tetrahedra(self) -> int:
        self._check()
        return int(self._angles.size)

    @property
    def xi(self) -> np.ndarray:
        """Bin centres [deg]."""
        return (np.arange(self.nbins) + 0.5) * (180.0 / self.nbins)

    @property
    def p(self) -> np.ndarray:
        """Number of generalised tetrahedra per bin."""
        self._check()
        return self._counts.copy()

    def report(self) -> dict:
        return {
            "xi": [float(v) for v in self.xi],
            "p": [int(v) for v in self.p],
            "n_tetrahedra": self.n_tetrahedra,
            "units": "xi in degrees",
        }
