"""Radial pair-correlation function g(r), thesis eq. (A.1).

g(r) = dN_r(r, r + dr) / (4 pi / 3 rho ((r + dr)^3 - r^3)), with dN_r the number of particle
centres in the shell around a reference particle, averaged over all reference particles, and
rho = N / V the number density. r is in units of the diameter d0 (r/d0). No edge correction
is applied along non-periodic axes (as in the thesis software), so g(r) decays there at
distances comparable to the box.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import InputError
from ..structure import Structure
from .neighbors import check_diameter, distance_histogram, mean_diameter


class RDF:
    """Pair-correlation function.

    r_max: cutoff in particle diameters (default 5); along periodic axes it is capped at half
    the shortest periodic edge (with a warning). bins_per_diameter: resolution per diameter
    (default 50, i.e. dr = 0.02 d0). diameter: d0 [m] (default: mean of 2 r_i).

    Results: `r` (bin centres, r/d0), `r_edges`, `g`, `counts` (pairs i < j per bin).
    """

    key = "rdf"

    def __init__(
        self,
        r_max: float = 5.0,
        bins_per_diameter: int = 50,
        diameter: float | None = None,
        device: str = "auto",
    ):
        if not np.isfinite(r_max) or r_max <= 0:
            raise InputError(f"rdf cutoff r_max must be positive (in diameters), got {r_max!r}")
        if int(bins_per_diameter) < 1:
            raise InputError(f"rdf resolution must be at least 1 bin per diameter, got {bins_per_diameter!r}")
        self.r_max = float(r_max)
        self.bins_per_diameter = int(bins_per_diameter)
        self.diameter = check_diameter(diameter)
        self.device = device
        self._computed = False

    def compute(self, structure: Structure, contacts=None) -> RDF:
        """contacts is accepted for a uniform interface and ignored."""
        if not isinstance(structure, Structure):
            raise InputError("RDF.compute expects a warpgel.Structure")
        d0 = mean_diameter(structure, self.diameter)
        dr = d0 / self.bins_per_diameter
        r_max = self.r_max * d0
        per = np.array(structure.box.periodic)
        if per.any():
            half = 0.5 * float(np.min(structure.box.L[per]))
            if r_max > half:
                nb_half = int(np.floor(half / dr + 1e-9))
                warnings.warn(
                    f"rdf: cutoff {self.r_max:g} d0 exceeds half the periodic box; using "
                    f"{nb_half * dr / d0:g} d0",
                    stacklevel=2,
                )
                r_max = nb_half * dr
        nb = int(round(r_max / dr))
        if nb < 1:
            raise InputError("rdf: the periodic box is shorter than two bins; raise the resolution")
        r_max = nb * dr
        counts = distance_histogram(structure, r_max, dr, self.device)
        edges = np.arange(nb + 1) * dr
        n = structure.n
        rho = n / structure.box.volume
        shell = 4.0 * np.pi / 3.0 * (edges[1:] ** 3 - edges[:-1] ** 3)
        with np.errstate(invalid="ignore", divide="ignore"):
            g = 2.0 * counts / (n * rho * shell) if n else np.zeros(nb)
        self._d0, self._edges, self._counts, self._g = d0, edges / d0, counts, g
        self._computed = True
        return self

    def _check(self):
        if not self._computed:
            raise InputError("RDF: call compute(structure) first")

    @property
    def r_edges(self) -> np.ndarray:
        self._check()
        return self._edges.copy()

    @property
    def r(self) -> np.ndarray:
        """Bin centres in units of d0."""
        self._check()
        return 0.5 * (self._edges[1:] + self._edges[:-1])

    @property
    def g(self) -> np.ndarray:
        self._check()
        return self._g.copy()

    @property
    def counts(self) -> np.ndarray:
        self._check()
        return self._counts.copy()

    @property
    def d0(self) -> float:
        self._check()
        return self._d0

    def report(self) -> dict:
        return {
            "r": [float(v) for v in self.r],
            "g": [float(v) for v in self.g],
            "dr": float(self._edges[1] - self._edges[0]),
            "r_max": float(self._edges[-1]),
            "units": "r in particle diameters d0",
        }
