"""Common neighbour distribution CN_0 .. CN_5 (thesis sec. 4.2.2, normalisation of app. A.2).

A configuration is a pair of contacting particles; its common neighbours are the particles
in contact with both. CN_n is the number of configurations with exactly n common neighbours
(n = 0 .. 5 for monodisperse spheres; larger n, possible with a generous tolerance or
polydisperse radii, extend the list). Appendix A.2 normalises CN_n by the mean coordination
number z: `CN_normalized` = CN_n / z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..structure import Structure
from .neighbors import ContactMethod, Pairs


def ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Concatenation of arange(s, s + c) for every (s, c), vectorised."""
    starts = np.asarray(starts, dtype=np.int64)
    counts = np.asarray(counts, dtype=np.int64)
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    first = np.cumsum(counts) - counts
    return np.repeat(starts - first, counts) + np.arange(total, dtype=np.int64)


@dataclass(frozen=True)
class Triangles:
    """Every (configuration, common neighbour): pair index p (into the contact list, i < j),
    common neighbour k and the directed edge indices i -> k and j -> k. Sorted by (p, k)."""

    pair: np.ndarray
    k: np.ndarray
    edge_ik: np.ndarray
    edge_jk: np.ndarray


def triangles(c: Pairs) -> Triangles:
    """All triangles of contacts, listed once per (contact pair, common neighbour)."""
    D = c.directed
    deg = np.diff(D.ptr)
    counts = deg[c.i]
    rows = np.repeat(np.arange(len(c), dtype=np.int64), counts)
    e_ik = ranges(D.ptr[c.i], counts)
    k = D.dst[e_ik]
    jj = c.j[rows]
    keep = k != jj
    rows, e_ik, k, jj = rows[keep], e_ik[keep], k[keep], jj[keep]
    e_jk = D.find(jj, k)
    keep = e_jk >= 0
    return Triangles(rows[keep], k[keep], e_ik[keep], e_jk[keep])


def common_neighbor_pairs(t: Triangles):
    """For every configuration, all pairs (a, b), a < b, of its common neighbours, as indices
    into the triangle list (vectorised over the offset within each configuration)."""
    m = t.pair.size
    if m < 2:
        z = np.zeros(0, dtype=np.int64)
        return z, z
    counts = np.bincount(t.pair)
    cmax = int(counts.max())
    a_list, b_list = [], []
    idx = np.arange(m, dtype=np.int64)
    for o in range(1, cmax):
        a, b = idx[:-o], idx[o:]
        same = t.pair[a] == t.pair[b]
        a_list.append(a[same])
        b_list.append(b[same])
    if not a_list:
        z = np.zeros(0, dtype=np.int64)
        return z, z
    return np.concatenate(a_list), np.concatenate(b_list)


class CommonNeighbors(ContactMethod):
    """Common neighbour distribution.

    Results: `per_pair` (number of common neighbours of each contact pair), `CN` (CN_n for
    n = 0 .. max(5, largest n)), `CN_normalized` (CN / mean coordination number, app. A.2),
    `z_mean`.
    """

    key = "common_neighbors"

    def compute(self, structure: Structure, contacts: Pairs | None = None) -> CommonNeighbors:
        c = self._contacts(structure, contacts)
        t = triangles(c)
        self._per_pair = np.bincount(t.pair, minlength=len(c)).astype(np.int64)
        self._cn = np.bincount(self._per_pair, minlength=6)
        self._z = float(np.mean(c.degrees)) if c.n else 0.0
        self._computed = True
        return self

    @property
    def per_pair(self) -> np.ndarray:
        self._check()
        return self._per_pair.copy()

    @property
    def CN(self) -> np.ndarray:  # noqa: N802 (thesis symbol)
        self._check()
        return self._cn.copy()

    @property
    def z_mean(self) -> float:
        self._check()
        return self._z

    @property
    def CN_normalized(self) -> np.ndarray:  # noqa: N802
        self._check()
        return self._cn / self._z if self._z > 0 else np.zeros(self._cn.size)

    def report(self) -> dict:
        return {
            "CN": [int(v) for v in self.CN],
            "CN_normalized": [float(v) for v in self.CN_normalized],
            "z_mean": self.z_mean,
        }
