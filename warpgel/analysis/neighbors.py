"""Neighbour search of the analysis suite: pairs i < j within a cutoff, via Warp hash grids.

Two criteria (appendix A.1, "general input parameters"):

- contacts: centre distance up to (1 + tolerance) * (r_i + r_j); with a prescribed diameter
  d (monodisperse analysis) up to (1 + tolerance) * d for every pair;
- a plain distance cutoff [m].

Distances use the minimum image along periodic axes. The search runs as Warp kernels
(`warpgel.kernels.pairs`) on the CPU or a CUDA device; results come back as numpy arrays
sorted by (i, j), so they do not depend on the device or the grid's internal order.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import InputError
from ..structure import Structure


def check_diameter(diameter: float | None) -> float | None:
    if diameter is None:
        return None
    try:
        d = float(diameter)
    except (TypeError, ValueError):
        raise InputError(f"diameter must be a positive number, got {diameter!r}") from None
    if not np.isfinite(d) or d <= 0:
        raise InputError(f"diameter must be positive, got {diameter!r}")
    return d


def mean_diameter(structure: Structure, diameter: float | None = None) -> float:
    """The reference diameter d0 [m]: `diameter` when given, else the mean of 2 r_i."""
    if diameter is not None:
        return check_diameter(diameter)
    if structure.n == 0:
        raise InputError("the structure has no particles")
    return float(2.0 * np.mean(structure.radii))


def check_tolerance(tolerance: float) -> float:
    t = float(tolerance)
    if not np.isfinite(t) or t < 0 or t >= 1:
        raise InputError(f"contact tolerance must lie in [0, 1), got {tolerance!r}")
    return t


@dataclass(frozen=True)
class Pairs:
    """Pairs i < j (sorted by i, then j) with minimum-image vectors x_j - x_i [m].

    `criterion` records how the pairs were found, e.g. ("contact", tolerance, diameter or None)
    or ("cutoff", r [m]); analysis methods check it before reusing a shared contact list.
    """

    n: int
    i: np.ndarray
    j: np.ndarray
    vectors: np.ndarray
    criterion: tuple = ()

    def __len__(self) -> int:
        return int(self.i.size)

    @cached_property
    def distances(self) -> np.ndarray:
        return np.sqrt(np.einsum("ij,ij->i", self.vectors, self.vectors))

    @cached_property
    def degrees(self) -> np.ndarray:
        """Number of partners of every particle (coordination number for contacts)."""
        return np.bincount(self.i, minlength=self.n) + np.bincount(self.j, minlength=self.n)

    @cached_property
    def directed(self) -> DirectedEdges:
        return DirectedEdges.from_pairs(self)

    def adjacency(self):
        """Symmetric scipy.sparse CSR matrix (int8 ones) of the pairs."""
        from scipy.sparse import csr_matrix

        rows = np.concatenate([self.i, self.j])
        cols = np.concatenate([self.j, self.i])
        data = np.ones(rows.size, dtype=np.int8)
        return csr_matrix((data, (rows, cols)), shape=(self.n, self.n))


@dataclass(frozen=True)
class DirectedEdges:
    """Both directions of every pair in CSR order: edge e goes src[e] -> dst[e].

    ptr[a]:ptr[a + 1] are the edges leaving particle a, sorted by dst; vec[e] = x_dst - x_src
    (minimum image) [m]; reverse[e] is the index of dst[e] -> src[e].
    """

    n: int
    src: np.ndarray
    dst: np.ndarray
    vec: np.ndarray
    ptr: np.ndarray
    reverse: np.ndarray

    @classmethod
    def from_pairs(cls, p: Pairs) -> DirectedEdges:
        m = len(p)
        src = np.concatenate([p.i, p.j]).astype(np.int64)
        dst = np.concatenate([p.j, p.i]).astype(np.int64)
        vec = np.concatenate([p.vectors, -p.vectors])
        order = np.lexsort((dst, src))
        src, dst, vec = src[order], dst[order], vec[order]
        ptr = np.zeros(p.n + 1, dtype=np.int64)
        np.cumsum(np.bincount(src, minlength=p.n), out=ptr[1:])
        inv = np.empty(2 * m, dtype=np.int64)
        inv[order] = np.arange(2 * m)
        # Edge k (k < m) and k + m are mirror images before sorting.
        partner = np.concatenate([np.arange(m, 2 * m), np.arange(m)])
        reverse = inv[partner[order]]
        return cls(p.n, src, dst, vec, ptr, reverse)

    def __len__(self) -> int:
        return int(self.src.size)

    def find(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Index of the edge a -> b for each (a, b), or -1 where a and b are not paired."""
        q = np.asarray(a, dtype=np.int64) * self.n + np.asarray(b, dtype=np.int64)
        if len(self) == 0:
            return np.full(q.shape, -1, dtype=np.int64)
        k = np.minimum(np.searchsorted(self.keys, q), len(self) - 1)
        return np.where(self.keys[k] == q, k, -1)

    @cached_property
    def keys(self) -> np.ndarray:
        """src * n + dst for every edge, increasing (CSR order)."""
        return self.src * self.n + self.dst


def _device_arrays(structure: Structure, radii: np.ndarray, device: str):
    import warp as wp

    x = wp.array(np.ascontiguousarray(structure.positions, dtype=np.float64), dtype=wp.vec3d, device=device)
    r = wp.array(np.ascontiguousarray(radii, dtype=np.float64), dtype=wp.float64, device=device)
    return x, r


def _grid(structure: Structure, cutoff: float, x, device: str):
    from ..grid import BoxGrid

    g = BoxGrid(structure.box, cutoff, structure.n, device)
    g.build(x)
    return g


def find_pairs(
    structure: Structure,
    *,
    cutoff: float | None = None,
    tolerance: float = 0.01,
    diameter: float | None = None,
    device: str = "auto",
) -> Pairs:
    """All pairs i < j within `cutoff` [m] or, without a cutoff, in contact (module docstring)."""
    import warp as wp

    from ..device import resolve
    from ..kernels import pairs as kp

    dev = resolve(device)
    n = structure.n
    if cutoff is not None:
        cutoff = float(cutoff)
        if not np.isfinite(cutoff) or cutoff <= 0:
            raise InputError(f"pair cutoff must be positive, got {cutoff!r}")
        radii = np.zeros(n)
        fixed, scale, reach = cutoff, 0.0, cutoff
        criterion = ("cutoff", cutoff)
    else:
        tol = check_tolerance(tolerance)
        radii = (
            np.full(n, 0.5 * mean_diameter(structure, diameter)) if diameter is not None else structure.radii
        )
        fixed, scale = 0.0, 1.0 + tol
        reach = scale * 2.0 * float(np.max(radii)) if n else 1.0
        criterion = ("contact", tol, None if diameter is None else float(diameter))
    empty = Pairs(n, np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), criterion)
    if n < 2:
        return empty
    x, r = _device_arrays(structure, radii, dev)
    g = _grid(structure, reach, x, dev)
    L = wp.vec3d(*structure.box.L)
    per = wp.vec3i(*(int(p) for p in structure.box.periodic))
    counts = wp.zeros(n, dtype=wp.int32, device=dev)
    args = [g.id, x, r, L, per, g.inv_cell, wp.float64(fixed), wp.float64(scale)]
    wp.launch(kp.count_pairs, dim=n, inputs=[*args, counts], device=dev)
    c = counts.numpy().astype(np.int64)
    total = int(c.sum())
    if total == 0:
        return empty
    if total >= 2**31 - 1:
        raise InputError(f"{total} pairs within the cutoff: too many for one search; lower the cutoff")
    offsets = np.zeros(n, dtype=np.int32)
    np.cumsum(c[:-1], out=offsets[1:])
    off = wp.array(offsets, dtype=wp.int32, device=dev)
    pj = wp.empty(total, dtype=wp.int32, device=dev)
    pd = wp.empty(total, dtype=wp.vec3d, device=dev)
    wp.launch(kp.fill_pairs, dim=n, inputs=[*args, off, pj, pd], device=dev)
    i = np.repeat(np.arange(n, dtype=np.int64), c)
    j = pj.numpy().astype(np.int64)
    d = pd.numpy().astype(np.float64).reshape(-1, 3)
    order = np.lexsort((j, i))
    return Pairs(n, i[order], j[order], d[order], criterion)


def contacts(
    structure: Structure, tolerance: float = 0.01, diameter: float | None = None, device: str = "auto"
) -> Pairs:
    """Contact pairs: centre distance <= (1 + tolerance) (r_i + r_j), or (1 + tolerance) d."""
    return find_pairs(structure, tolerance=tolerance, diameter=diameter, device=device)


def resolve_contacts(
    structure: Structure, contacts_: Pairs | None, tolerance: float, diameter: float | None, device: str
) -> Pairs:
    """Reuse a shared contact list when it was found with the same criterion, else search."""
    tol = check_tolerance(tolerance)
    want = ("contact", tol, None if diameter is None else float(diameter))
    if contacts_ is None:
        return contacts(structure, tol, diameter, device)
    if contacts_.n != structure.n:
        raise InputError(f"contact list is for {contacts_.n} particles, the structure has {structure.n}")
    if contacts_.criterion != want:
        raise InputError(f"contact list was found with {contacts_.criterion}, this method needs {want}")
    return contacts_


def distance_histogram(structure: Structure, r_max: float, dr: float, device: str = "auto") -> np.ndarray:
    """Histogram of pair distances i < j on bins [k dr, (k+1) dr) below r_max [m] (int64)."""
    import warp as wp

    from ..device import resolve
    from ..kernels import pairs as kp

    dev = resolve(device)
    nb = int(np.ceil(r_max / dr - 1e-9))
    if structure.n < 2 or nb <= 0:
        return np.zeros(max(nb, 0), dtype=np.int64)
    x, _ = _device_arrays(structure, np.zeros(structure.n), dev)
    g = _grid(structure, r_max, x, dev)
    hist = wp.zeros(nb, dtype=wp.int32, device=dev)
    wp.launch(
        kp.pair_distance_histogram,
        dim=structure.n,
        inputs=[
            g.id,
            x,
            wp.vec3d(*structure.box.L),
            wp.vec3i(*(int(p) for p in structure.box.periodic)),
            g.inv_cell,
            wp.float64(r_max),
            wp.float64(dr),
            hist,
        ],
        device=dev,
    )
    return hist.numpy().astype(np.int64)


class ContactMethod:
    """Shared configuration of the contact-based methods (appendix A.1 general inputs).

    tolerance: contact when the centre distance is at most (1 + tolerance) (r_i + r_j);
    diameter: prescribed particle diameter d0 [m] (monodisperse analysis: every contact
    distance is (1 + tolerance) d0); None takes the radii of the structure;
    device: Warp device of the neighbour search ("auto", "cpu", "cuda").
    """

    key = ""

    def __init__(self, tolerance: float = 0.01, diameter: float | None = None, device: str = "auto"):
        self.tolerance = check_tolerance(tolerance)
        self.diameter = check_diameter(diameter)
        self.device = device
        self._computed = False

    def _contacts(self, structure: Structure, contacts: Pairs | None) -> Pairs:
        if not isinstance(structure, Structure):
            raise InputError(f"{type(self).__name__}.compute expects a warpgel.Structure")
        return resolve_contacts(structure, contacts, self.tolerance, self.diameter, self.device)

    def _check(self):
        if not self._computed:
            raise InputError(f"{type(self).__name__}: call compute(structure) first")
