"""Pore size distribution from the exclusion probability (thesis sec. 5.2.1, 5.3.1, 7.2.2).

Random test points are drawn uniformly in the box; those outside every particle lie in the
pore space, and for each of them the distance r_P to the nearest particle surface is the
radius of the largest test sphere that fits there. All lengths of the results are in units
of the particle radius r0 (r/r0, as in thesis Fig. 5.3 and 5.4); r0 is the mean radius.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp
from scipy.optimize import curve_fit
from scipy.special import erfc

from warpgel.device import resolve
from warpgel.errors import InputError
from warpgel.grid import BoxGrid
from warpgel.structure import Structure

_CHUNK = 1 << 22  # test points per batch (host memory ~100 MB per batch)


def surface_distances(structure: Structure, points, device: str = "auto") -> np.ndarray:
    """Signed distance [m] from each point to the nearest particle surface (exact).

    s(p) = min_j (|minimum_image(p - x_j)| - r_j), negative inside a particle. Points must lie
    in the box (wrapped on periodic axes). Runs a Warp hash-grid pass with a cutoff of about
    one inter-particle spacing; points whose nearest surface lies beyond the grid's reach
    are retried with a doubled cutoff, and the few left when the cutoff reaches half the box
    go through an exact all-particle pass, so the result never depends on the cutoff.
    """
    dev = resolve(device)
    p_host = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    m = p_host.shape[0]
    out = np.empty(m, dtype=np.float64)
    if m == 0:
        return out
    if structure.n == 0:
        raise InputError("pore probes need at least one particle")
    box = structure.box
    L = box.L
    Lw = wp.vec3d(*L)
    per = wp.vec3i(*(int(p) for p in box.periodic))
    centres = wp.array(structure.positions, dtype=wp.vec3d, device=dev)
    radii = wp.array(structure.radii, dtype=wp.float64, device=dev)
    pts = wp.array(p_host, dtype=wp.vec3d, device=dev)
    dist = wp.empty(m, dtype=wp.float64, device=dev)
    flag = wp.empty(m, dtype=wp.int32, device=dev)
    r_max = float(structure.radii.max())
    spacing = (box.volume / structure.n) ** (1.0 / 3.0)
    cutoff = max(2.0 * r_max, spacing)
    todo_host = np.arange(m, dtype=np.int32)
    todo = wp.array(todo_host, dtype=wp.int32, device=dev)
    from warpgel.kernels.probes import nearest_surface_all, nearest_surface_grid

    while todo_host.size and cutoff <= 0.5 * float(L.min()):
        grid = BoxGrid(box, cutoff, structure.n, dev)
        grid.build(centres)
        limit = float(grid.cell.min()) - r_max
        if limit > 0.0:
            wp.launch(
                nearest_surface_grid,
                dim=todo_host.size,
                inputs=[grid.id, grid.inv_cell, centres, radii, pts, todo, Lw, per, wp.float64(limit)],
                outputs=[dist, flag],
                device=dev,
            )
            left = flag.numpy()[todo_host] != 0
            todo_host = todo_host[left]
            todo = wp.array(todo_host, dtype=wp.int32, device=dev)
        cutoff *= 2.0
    if todo_host.size:
        wp.launch(
            nearest_surface_all,
            dim=todo_host.size,
            inputs=[centres, radii, pts, todo, Lw, per],
            outputs=[dist],
            device=dev,
        )
    out[:] = dist.numpy()
    return out


def _erfc_model(x, a, b):
    """Thesis eq. 5.6 / 7.2: P(r_P > r) = 1 - erf((r/r0 - b) / (a sqrt 2))."""
    return erfc((x - b) / (a * math.sqrt(2.0)))


class PoreSizes:
    """Pore size distribution by Monte Carlo exclusion probability (thesis sec. 5.2.1).

    Parameters
    ----------
    n_points: number of random test points drawn uniformly in the box (thesis: 1e6).
    seed: seed of the test-point generator (numpy PCG64; the thesis used a Mersenne
        Twister); the same seed gives the same points on every device.
    device: "auto" | "cpu" | "cuda" for the Warp probe kernels.
    resolution: radial bin width delta_r / r0 of the empirical distribution.

    Results (after ``compute``), lengths in units of r0 (mean particle radius):
    ``r``: bin centres r_i / r0 = (i + 1/2) delta_r / r0.
    ``E_V``: exclusion probability E_V(r) as a probability density of r_P / r0 over the
        pore-space points (sums to 1 / delta_r), thesis Fig. 5.3.
    ``P_greater``: P(r_P > r_i), the fraction of pore-space points farther than r_i from
        every surface, i.e. sum_{r' > r} E_V(r') delta_r (thesis Fig. 5.4).
    ``a``, ``b``, ``r2``: least-squares fit of eq. 5.6, P(r_P > r) = 1 - erf((r/r0 - b) /
        (a sqrt 2)) (a: width, b: location, both in r0), and its R^2.
    ``I_ps``: eq. 5.9, I_ps = (delta_r / r0) sum_{r_i > 0} P(r_P > r_i) (dimensionless).
    ``void_fraction``: fraction of test points in the pore space (1 - covered fraction).
    ``distances``: r_P [m] of every pore-space test point.
    """

    def __init__(
        self, n_points: int = 1_000_000, seed: int = 0, device: str = "auto", resolution: float = 0.02
    ):
        if int(n_points) < 1:
            raise InputError(f"pore probes need at least one test point, got n_points={n_points}")
        if not (np.isfinite(resolution) and resolution > 0):
            raise InputError(f"pore-size resolution must be positive, got {resolution}")
        self.n_points = int(n_points)
        self.seed = seed
        self.device = device
        self.resolution = float(resolution)
        self._done = False

    def compute(self, structure: Structure) -> PoreSizes:
        box = structure.box
        rng = np.random.default_rng(self.seed)
        parts, n_in = [], 0
        for start in range(0, self.n_points, _CHUNK):
            k = min(_CHUNK, self.n_points - start)
            p = rng.random((k, 3)) * box.L  # uniform in [0, L)
            d = surface_distances(structure, p, self.device)
            sel = d > 0.0
            n_in += int(sel.sum())
            parts.append(d[sel])
        d = np.concatenate(parts)
        self._distances = d
        self._void_fraction = n_in / self.n_points
        r0 = float(np.mean(structure.radii))
        self._r0 = r0
        if d.size == 0:
            raise InputError("no test point fell in the pore space: the particles fill the box")
        x = np.sort(d / r0)
        dr = self.resolution
        nb = max(1, int(math.ceil(x[-1] / dr)))
        edges = dr * np.arange(nb + 1)
        counts, _ = np.histogram(x, bins=edges)
        counts[-1] += int(np.sum(x > edges[-1]))  # guard against rounding at the top edge
        r = 0.5 * (edges[:-1] + edges[1:])
        self._r = r
        self._E_V = counts / (x.size * dr)
        self._P = 1.0 - np.searchsorted(x, r, side="right") / x.size
        self._I_ps = float(dr * np.sum(self._P[r > 0]))
        self._fit()
        self._done = True
        return self

    def _fit(self) -> None:
        r, P = self._r, self._P
        a0 = max(float(np.std(self._distances / self._r0)), 1e-3)
        try:
            (a, b), _ = curve_fit(_erfc_model, r, P, p0=(a0, 0.0), bounds=([1e-9, -np.inf], [np.inf, np.inf]))
            res = P - _erfc_model(r, a, b)
            ss_tot = float(np.sum((P - P.mean()) ** 2))
            r2 = 1.0 - float(np.sum(res**2)) / ss_tot if ss_tot > 0 else float("nan")
            self._a, self._b, self._r2 = float(a), float(b), r2
        except (RuntimeError, ValueError):
            self._a = self._b = self._r2 = float("nan")

    def _need(self):
        if not self._done:
            raise InputError("PoreSizes: call compute(structure) first")

    @property
    def r(self) -> np.ndarray:
        self._need()
        return self._r.copy()

    @property
    def E_V(self) -> np.ndarray:
        self._need()
        return self._E_V.copy()

    @property
    def P_greater(self) -> np.ndarray:
        self._need()
        return self._P.copy()

    @property
    def a(self) -> float:
        self._need()
        return self._a

    @property
    def b(self) -> float:
        self._need()
        return self._b

    @property
    def r2(self) -> float:
        self._need()
        return self._r2

    @property
    def I_ps(self) -> float:
        self._need()
        return self._I_ps

    @property
    def void_fraction(self) -> float:
        self._need()
        return self._void_fraction

    @property
    def distances(self) -> np.ndarray:
        self._need()
        return self._distances.copy()

    @property
    def r0(self) -> float:
        self._need()
        return self._r0

    def report(self) -> dict:
        """JSON-able dict of the ``pore_sizes`` report key (lengths in r0)."""
        self._need()

        def num(v):
            return None if not np.isfinite(v) else float(v)

        return {
            "r": self._r.tolist(),
            "E_V": self._E_V.tolist(),
            "P_greater": self._P.tolist(),
            "a": num(self._a),
            "b": num(self._b),
            "r2": num(self._r2),
            "I_ps": float(self._I_ps),
            "void_fraction": float(self._void_fraction),
        }
