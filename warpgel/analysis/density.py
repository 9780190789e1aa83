"""Density-fluctuation method (thesis sec. 5.2.2, 5.3.2, 7.2.2).

The box is cut into n_c^3 cells by a grid anchored at the box origin (n_c cells along each
axis, n_c = 2..n_c_max); per cell the number of particle centres is counted, and the
relative fluctuation sigma_ppc / E_ppc of that count is recorded as a function of n_c.
Grid spacings are reported as l_c / d0, with l_c = (V_box / n_c^3)^(1/3) (= L_box / n_c for
the cubic boxes of the thesis) and d0 = 2 x the mean particle radius.
"""

from __future__ import annotations

import numpy as np

from warpgel.errors import InputError
from warpgel.structure import Structure


def cell_counts(structure: Structure, n_c: int) -> np.ndarray:
    """Number of particle centres in each of the n_c^3 grid cells (flat array)."""
    L = structure.box.L
    idx = np.floor(structure.positions * (n_c / L)).astype(np.int64)
    np.clip(idx, 0, n_c - 1, out=idx)  # centres on the upper face of a closed box
    flat = (idx[:, 0] * n_c + idx[:, 1]) * n_c + idx[:, 2]
    return np.bincount(flat, minlength=n_c**3)


class DensityFluctuation:
    """Relative density fluctuations sigma_ppc / E_ppc versus grid spacing (thesis sec. 5.2.2).

    Parameters
    ----------
    nc_max: largest number of cells per axis (thesis: 33, the last n_c below 34 where the
        curves of all structures coincide).
    nc_min: smallest number of cells per axis (thesis: 2).

    Results (after ``compute``):
    ``n_c``: cells per axis, nc_min..nc_max.
    ``l_c``: grid spacing l_c / d0 (dimensionless).
    ``E``: mean number of centres per cell E_ppc = N / n_c^3.
    ``sigma``: standard deviation sigma_ppc of the count per cell (population, ddof = 0).
    ``sigma_over_E``: sigma_ppc / E_ppc (thesis Fig. 5.5).
    ``I_df``: eq. 5.10 / 7.3, I_df = sum_{n_c <= nc_max} sigma_ppc / E_ppc (n_c).
    ``difference(other)``: Delta(n_c) against another computed DensityFluctuation, eq. 5.3
        (eq. 5.4 / 7.4 when both structures have the same N and volume fraction).
    """

    def __init__(self, nc_max: int = 33, nc_min: int = 2):
        nc_max, nc_min = int(nc_max), int(nc_min)
        if nc_min < 1 or nc_max < nc_min:
            raise InputError(f"density fluctuation needs 1 <= nc_min <= nc_max, got {nc_min}, {nc_max}")
        self.nc_max = nc_max
        self.nc_min = nc_min
        self._done = False

    def compute(self, structure: Structure) -> DensityFluctuation:
        if structure.n == 0:
            raise InputError("density fluctuation needs at least one particle")
        nc = np.arange(self.nc_min, self.nc_max + 1)
        sig = np.empty(nc.size)
        for k, n in enumerate(nc):
            sig[k] = np.std(cell_counts(structure, int(n)))
        self._n_c = nc
        self._E = structure.n / nc.astype(np.float64) ** 3
        self._sigma = sig
        self._ratio = sig / self._E
        d0 = 2.0 * float(np.mean(structure.radii))
        self._d0 = d0
        self._l_c = structure.box.volume ** (1.0 / 3.0) / nc / d0
        self._done = True
        return self

    def _need(self):
        if not self._done:
            raise InputError("DensityFluctuation: call compute(structure) first")

    @property
    def n_c(self) -> np.ndarray:
        self._need()
        return self._n_c.copy()

    @property
    def l_c(self) -> np.ndarray:
        self._need()
        return self._l_c.copy()

    @property
    def E(self) -> np.ndarray:
        self._need()
        return self._E.copy()

    @property
    def sigma(self) -> np.ndarray:
        self._need()
        return self._sigma.copy()

    @property
    def sigma_over_E(self) -> np.ndarray:
        self._need()
        return self._ratio.copy()

    @property
    def I_df(self) -> float:
        self._need()
        return float(np.sum(self._ratio))

    def difference(self, other: DensityFluctuation) -> dict:
        """Delta(n_c) = [sigma^i/E^i - sigma^j/E^j](n_c), self = i, other = j (eq. 5.3).

        Equals eq. 5.4 / 7.4, (sigma^i - sigma^j) / E_ppc, for equal N and volume fraction.
        Returns {"n_c", "l_c" (l_c / d0 of self), "delta"} over the n_c both share.
        """
        self._need()
        other._need()
        common, ia, ib = np.intersect1d(self._n_c, other._n_c, return_indices=True)
        return {
            "n_c": common.tolist(),
            "l_c": self._l_c[ia].tolist(),
            "delta": (self._ratio[ia] - other._ratio[ib]).tolist(),
        }

    def report(self) -> dict:
        """JSON-able dict of the ``density_fluctuation`` report key (l_c in d0)."""
        self._need()
        return {
            "n_c": self._n_c.tolist(),
            "l_c": self._l_c.tolist(),
            "sigma_over_E": self._ratio.tolist(),
            "I_df": self.I_df,
        }


def density_difference(first: Structure, second: Structure, nc_max: int = 33, nc_min: int = 2) -> dict:
    """Delta(n_c) between two structures (eq. 5.3 / 5.4) against l_c / d0 of the first."""
    a = DensityFluctuation(nc_max, nc_min).compute(first)
    b = DensityFluctuation(nc_max, nc_min).compute(second)
    return a.difference(b)
