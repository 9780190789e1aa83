"""Coordination numbers: contacts per particle, their histogram, mean z and spread (app. A.1)."""

from __future__ import annotations

import numpy as np

from ..structure import Structure
from .neighbors import ContactMethod, Pairs


class Coordination(ContactMethod):
    """Coordination number distribution.

    >>> c = Coordination(tolerance=0.01).compute(structure)
    >>> c.mean, c.std, c.histogram  # histogram[k] = number of particles with k contacts

    The standard deviation is the population one (ddof = 0), sigma_z of the thesis.
    """

    key = "coordination"

    def compute(self, structure: Structure, contacts: Pairs | None = None) -> Coordination:
        c = self._contacts(structure, contacts)
        self._z = np.asarray(c.degrees, dtype=np.int64)
        self._n_contacts = len(c)
        self._computed = True
        return self

    @property
    def z(self) -> np.ndarray:
        """Number of contacts of each particle, (N,) int."""
        self._check()
        return self._z.copy()

    @property
    def mean(self) -> float:
        self._check()
        h = self.histogram
        return float(np.dot(np.arange(h.size), h) / h.sum()) if self._z.size else 0.0

    @property
    def std(self) -> float:
        """Population standard deviation, from the histogram (independent of particle order)."""
        self._check()
        if not self._z.size:
            return 0.0
        h = self.histogram
        k = np.arange(h.size)
        return float(np.sqrt(np.dot((k - self.mean) ** 2, h) / h.sum()))

    @property
    def histogram(self) -> np.ndarray:
        """histogram[k]: number of particles with exactly k contacts, k = 0 .. max z."""
        self._check()
        return np.bincount(self._z, minlength=1)

    @property
    def n_contacts(self) -> int:
        self._check()
        return self._n_contacts

    def report(self) -> dict:
        return {
            "mean": self.mean,
            "std": self.std,
            "histogram": [int(v) for v in self.histogram],
            "n_contacts": self.n_contacts,
        }
