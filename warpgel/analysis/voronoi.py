"""Voronoi volume distribution (thesis sec. 5.2.3, 5.3.3, 7.2.2).

The tessellation is Qhull's (scipy.spatial.Voronoi), as in the thesis. Periodic boxes are
handled by adding images of the particles that lie within a margin of each periodic face
(shifted by +-L); closed (non-periodic) axes get mirror images reflected in the faces, so
the cells are clipped by the box walls and the volumes still sum to the box volume. Only
the cells of the original particles are kept. A cell is accepted when, for each of its
vertices v, the empty sphere through v and the particle centre lies inside the region
covered by originals and images; otherwise the margin is doubled and the tessellation
redone, so the result does not depend on the margin.

The tessellation is of the particle centres (plain Voronoi, as in the thesis, which treats
monosized spheres); radii enter only through V_min.

Cell volumes come from the ridges (faces): a face of area A shared by centres p and q lies
on the bisecting plane at distance |p - q| / 2 from each, adding A |p - q| / 6 to both cells.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.optimize import curve_fit
from scipy.spatial import QhullError
from scipy.spatial import Voronoi as _QhullVoronoi
from scipy.special import gammaln

from warpgel.errors import InputError
from warpgel.structure import Structure

V_MIN_FACTOR = 1.325  # V_min / V_sphere for a regular close packing (thesis sec. 5.2.3)


def _images(x: np.ndarray, L: np.ndarray, periodic, margin: float, on_face: float):
    """Originals plus periodic / mirror images within `margin` of the box; (points, source).

    A centre within `on_face` of a closed face is its own mirror image there, so it gets
    none (its cell is then symmetric about the face; see voronoi_volumes).
    """
    n = x.shape[0]
    choices = []
    for a in range(3):
        c = x[:, a]
        lo, hi = -margin, L[a] + margin
        everywhere = np.ones(n, dtype=bool)
        if periodic[a]:
            opts = [(c, everywhere), (c - L[a], everywhere), (c + L[a], everywhere)]
        else:
            opts = [(c, everywhere), (2.0 * L[a] - c, c < L[a] - on_face), (-c, c > on_face)]
        choices.append([(o, allowed & (o >= lo) & (o <= hi)) for o, allowed in opts])
    pts, src = [x], [np.arange(n)]
    for combo in itertools.product(range(3), repeat=3):
        if combo == (0, 0, 0):
            continue
        ok = choices[0][combo[0]][1] & choices[1][combo[1]][1] & choices[2][combo[2]][1]
        if not ok.any():
            continue
        idx = np.flatnonzero(ok)
        pts.append(np.stack([choices[a][combo[a]][0][idx] for a in range(3)], axis=1))
        src.append(idx)
    return np.concatenate(pts), np.concatenate(src)


def _ridge_arrays(vor):
    """Flattened ridge vertex lists: (ridge points (R, 2), vertex ids, ridge id per vertex)."""
    rv = vor.ridge_vertices
    lengths = np.fromiter(map(len, rv), dtype=np.int64, count=len(rv))
    flat = np.fromiter(itertools.chain.from_iterable(rv), dtype=np.int64, count=int(lengths.sum()))
    rid = np.repeat(np.arange(len(rv)), lengths)
    return np.asarray(vor.ridge_points, dtype=np.int64), flat, rid, lengths


def voronoi_volumes(structure: Structure, margin: float | None = None, max_tries: int = 6) -> np.ndarray:
    """Voronoi cell volume [m^3] of every particle of a (periodic or closed) box.

    On closed axes the cells are clipped by the walls (mirror images); a centre lying on a
    wall (within 1e-10 mean spacings) has a cell symmetric about that wall, of which the half
    inside the box is kept. The volumes sum to the box volume.
    `margin` [m]: initial width of the image layer (default 2.5 mean spacings); it grows
    automatically until every cell passes the empty-sphere check.
    """
    n = structure.n
    if n < 2:
        raise InputError("a Voronoi tessellation needs at least 2 particles")
    box = structure.box
    scale = (box.volume / n) ** (1.0 / 3.0)  # tessellate in units of the mean spacing
    x = structure.positions / scale
    L = box.L / scale
    if np.unique(np.round(x, 12), axis=0).shape[0] != n:
        raise InputError("Voronoi tessellation: two particles share the same centre")
    on_face = 1e-10
    closed = ~np.asarray(box.periodic)
    faces = np.sum(closed & ((x <= on_face) | (x >= L - on_face)), axis=1)
    m = 2.5 if margin is None else float(margin) / scale
    for _ in range(max_tries):
        m = min(m, float(L.min()))
        pts, src = _images(x, L, box.periodic, m, on_face)
        try:
            vor = _QhullVoronoi(pts)
        except QhullError as e:
            first = str(e).strip().splitlines()[0] if str(e).strip() else "degenerate input"
            raise InputError(f"Voronoi tessellation failed in Qhull: {first}") from None
        vols, needed = _cell_volumes(vor, n, L, m)
        if needed <= m:
            if np.any(vols <= 0):
                bad = int(np.flatnonzero(vols <= 0)[0])
                raise InputError(
                    f"Voronoi tessellation: particle {bad} got no cell (centres nearly coincide)"
                )
            return vols * 0.5**faces * scale**3
        if m >= float(L.min()):
            break
        # Cells computed from too few images are too large, so `needed` over-estimates the
        # margin that suffices: one more try at it (at least 1.5 m) normally settles it.
        m = max(1.5 * m, 1.02 * needed) if np.isfinite(needed) else 2.0 * m
    raise InputError("Voronoi tessellation: cells of the originals stay open; too few particles for the box")


def _cell_volumes(vor, n: int, L: np.ndarray, m: float):
    """Volumes of cells 0..n-1 and the image margin their empty-sphere check needs.

    Each vertex v of an original's cell is the centre of a sphere through that particle's
    centre with no centre inside; the cell is final when every such sphere lies within the
    region [-m, L + m] that holds all originals and images. Returns (volumes, needed margin),
    the margin being inf when a cell is open.
    """
    pts = vor.points
    rp, flat, rid, lengths = _ridge_arrays(vor)
    keep = (rp[:, 0] < n) | (rp[:, 1] < n)
    if np.any(flat[keep[rid]] < 0):
        return None, np.inf  # an original's cell is unbounded: the margin is too small
    vmask = keep[rid]
    v_ids = flat[vmask]
    owner = np.concatenate([rp[rid[vmask], 0], rp[rid[vmask], 1]])
    v_all = np.concatenate([v_ids, v_ids])
    sel = owner < n
    vv = vor.vertices[v_all[sel]]
    rad = np.linalg.norm(vv - pts[owner[sel]], axis=1)[:, None]
    needed = float(max(np.max(rad - vv), np.max(vv + rad - L)))
    if needed > m:
        return None, needed
    # Face areas: order each face's vertices by angle about its centroid, then fan-sum.
    r_idx = np.flatnonzero(keep)
    lens = lengths[r_idx]
    starts = np.concatenate([[0], np.cumsum(lengths)])[r_idx]
    order = np.repeat(starts - np.concatenate([[0], np.cumsum(lens)[:-1]]), lens) + np.arange(lens.sum())
    verts = vor.vertices[flat[order]]
    fid = np.repeat(np.arange(r_idx.size), lens)
    cnt = lens.astype(np.float64)
    cen = (
        np.stack([np.bincount(fid, verts[:, a], minlength=r_idx.size) for a in range(3)], axis=1)
        / cnt[:, None]
    )
    p, q = pts[rp[r_idx, 0]], pts[rp[r_idx, 1]]
    normal = q - p
    dist = np.linalg.norm(normal, axis=1)
    normal /= dist[:, None]
    helper = np.where(np.abs(normal[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u, axis=1)[:, None]
    w = np.cross(normal, u)
    rel = verts - cen[fid]
    ang = np.arctan2(np.einsum("ij,ij->i", rel, w[fid]), np.einsum("ij,ij->i", rel, u[fid]))
    srt = np.lexsort((ang, fid))
    rel, fid_s = rel[srt], fid[srt]
    first = np.concatenate([[0], np.cumsum(lens)[:-1]])
    nxt = np.arange(rel.shape[0]) + 1
    last = first + lens - 1
    nxt[last] = first
    tri = np.einsum("ij,ij->i", np.cross(rel, rel[nxt]), normal[fid_s])
    area = 0.5 * np.bincount(fid_s, tri, minlength=r_idx.size)
    area[lens < 3] = 0.0
    contrib = area * dist / 6.0
    vols = np.zeros(n)
    a_side, b_side = rp[r_idx, 0], rp[r_idx, 1]
    ma, mb = a_side < n, b_side < n
    vols += np.bincount(a_side[ma], contrib[ma], minlength=n)
    vols += np.bincount(b_side[mb], contrib[mb], minlength=n)
    return vols, needed


def _log_kgamma(nu, k):
    """log of eq. 5.5 in nu = V_f / mean(V_f): f = k^k / Gamma(k) nu^(k-1) exp(-k nu)."""
    return k * np.log(k) - gammaln(k) + (k - 1.0) * np.log(nu) - k * nu


def _kgamma(nu, k):
    nu = np.asarray(nu, dtype=np.float64)
    out = np.zeros_like(nu)
    pos = nu > 0
    out[pos] = np.exp(_log_kgamma(nu[pos], k))
    return out


class Voronoi:
    """Voronoi volumes and the k-gamma free-volume distribution (thesis sec. 5.2.3, 5.3.3).

    Parameters
    ----------
    bin_width: width of the nu bins of P(nu).
    v_min_factor: V_min / V_sphere (thesis: 1.325, the regular close packing); 0 gives the
        plain volume distribution (e.g. for point processes).

    Results (after ``compute``):
    ``volumes``: Voronoi volume V_i [m^3] per particle (input order).
    ``free_volumes``: V_i^f = V_i - V_min [m^3], V_min = v_min_factor * 4/3 pi r_i^3.
    ``nu_values``: nu_i = V_i^f / mean(V^f) per particle.
    ``nu``, ``p``: bin centres and the probability density P(nu) (thesis Fig. 5.8).
    ``k_fit``, ``r2``: least-squares fit of the k-gamma density, eq. 5.5 written in nu,
        f(nu, k) = k^k / Gamma(k) nu^(k-1) exp(-k nu), to P(nu), and its R^2.
    ``k_empirical``: k = mean(V^f)^2 / var(V^f) (thesis sec. 5.2.3).
    """

    def __init__(self, bin_width: float = 0.05, v_min_factor: float = V_MIN_FACTOR):
        if not (np.isfinite(bin_width) and bin_width > 0):
            raise InputError(f"Voronoi bin width must be positive, got {bin_width}")
        if not (np.isfinite(v_min_factor) and v_min_factor >= 0):
            raise InputError(f"v_min_factor must be >= 0, got {v_min_factor}")
        self.bin_width = float(bin_width)
        self.v_min_factor = float(v_min_factor)
        self._done = False

    def compute(self, structure: Structure) -> Voronoi:
        vols = voronoi_volumes(structure)
        v_min = self.v_min_factor * 4.0 / 3.0 * np.pi * structure.radii**3
        vf = vols - v_min
        mean = float(np.mean(vf))
        if mean <= 0:
            raise InputError(
                "mean Voronoi free volume is not positive: the packing is denser than V_min allows"
            )
        nu = vf / mean
        self._volumes, self._vf, self._nu_i = vols, vf, nu
        self._k_emp = mean**2 / float(np.var(vf)) if np.var(vf) > 0 else float("inf")
        bw = self.bin_width
        lo = min(0.0, bw * np.floor(nu.min() / bw))
        hi = max(bw, bw * np.ceil(nu.max() / bw))
        nb = max(1, int(round((hi - lo) / bw)))
        edges = lo + bw * np.arange(nb + 1)
        counts, _ = np.histogram(nu, bins=edges)
        self._nu = 0.5 * (edges[:-1] + edges[1:])
        self._p = counts / (nu.size * bw)
        self._fit()
        self._done = True
        return self

    def _fit(self):
        nu, p = self._nu, self._p
        k0 = self._k_emp if np.isfinite(self._k_emp) else 100.0
        k0 = float(np.clip(k0, 0.1, 1e4))
        try:
            (k,), _ = curve_fit(_kgamma, nu, p, p0=(k0,), bounds=([1e-3], [1e5]))
            res = p - _kgamma(nu, k)
            ss_tot = float(np.sum((p - p.mean()) ** 2))
            self._k_fit = float(k)
            self._r2 = 1.0 - float(np.sum(res**2)) / ss_tot if ss_tot > 0 else float("nan")
        except (RuntimeError, ValueError):
            self._k_fit = self._r2 = float("nan")

    def _need(self):
        if not self._done:
            raise InputError("Voronoi: call compute(structure) first")

    @property
    def volumes(self) -> np.ndarray:
        self._need()
        return self._volumes.copy()

    @property
    def free_volumes(self) -> np.ndarray:
        self._need()
        return self._vf.copy()

    @property
    def nu_values(self) -> np.ndarray:
        self._need()
        return self._nu_i.copy()

    @property
    def nu(self) -> np.ndarray:
        self._need()
        return self._nu.copy()

    @property
    def p(self) -> np.ndarray:
        self._need()
        return self._p.copy()

    @property
    def k_fit(self) -> float:
        self._need()
        return self._k_fit

    @property
    def k_empirical(self) -> float:
        self._need()
        return self._k_emp

    @property
    def r2(self) -> float:
        self._need()
        return self._r2

    def report(self) -> dict:
        """JSON-able dict of the ``voronoi`` report key."""
        self._need()

        def num(v):
            return None if not np.isfinite(v) else float(v)

        return {
            "nu": self._nu.tolist(),
            "p": self._p.tolist(),
            "k_fit": num(self._k_fit),
            "k_empirical": num(self._k_emp),
            "r2": num(self._r2),
        }
