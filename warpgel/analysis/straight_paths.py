"""Straight paths: quasi-linear chains of contacting particles (thesis secs. 4.2.2, 8.2.4).

A straight path of length l >= 3 is a chain of l distinct particles P1 .. Pl, each in contact
with the next, in which every bond vector P_k -> P_k+1 deviates by less than theta_c from the
previous one. Chains may cross periodic faces (bond vectors are minimum-image vectors). The
definition is recursive, so a chain of length l also contains chains of length l - 1 that
count too (a straight chain of n particles holds n - l + 1 paths of length l). Every
undirected chain counts once.

Reported: SP_l for l = 3 .. l_max; the fit SP_l ~ exp(-lambda l) (least squares on ln SP_l,
weighted by SP_l, i.e. by the inverse Poisson variance of ln SP_l; R^2 of that weighted fit);
SP_mean = sum l SP_l / sum SP_l; SP_{l >= l0} = sum_{l >= l0} SP_l.

Algorithm. Directed contact edges e = (a -> b) form a transition graph: e -> f = (b -> c) when
c != a and the angle between the bond vectors is below theta_c. Directed chains of l
particles are walks of l - 2 transitions; their numbers follow from l - 3 sparse integer
mat-vec products (the transfer matrix), an upper bound that is exact while no walk can meet
a particle twice. The paths themselves are enumerated level by level with numpy (every
frontier path extended by all its transitions at once, revisits filtered), which gives the
exact counts and the particle ids for export. Enumeration is skipped when the transfer-matrix
bound says the paths would not fit `max_elements`; then the counts are the transfer-matrix
ones, exact up to the length `exact_up_to` (a walk can revisit a particle only after a closed
loop, which needs more than 180 / theta_c + 1 bonds by Fenchel's theorem, or after crossing a
whole periodic box), and `exact` reports whether all of them are exact.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..structure import Structure
from .common_neighbors import ranges
from .neighbors import ContactMethod, Pairs


def exponential_fit(l: np.ndarray, counts: np.ndarray):
    """Fit counts ~ A exp(-lambda l) by weighted least squares on ln(counts), weights = counts.

    Returns (lambda, A, r2); (None, None, None) with fewer than two non-zero counts.
    """
    l = np.asarray(l, dtype=np.float64)
    y = np.asarray(counts, dtype=np.float64)
    ok = y > 0
    if np.count_nonzero(ok) < 2:
        return None, None, None
    l, y = l[ok], y[ok]
    w = y
    ly = np.log(y)
    W = w.sum()
    lm, ym = (w * l).sum() / W, (w * ly).sum() / W
    sxx = (w * (l - lm) ** 2).sum()
    sxy = (w * (l - lm) * (ly - ym)).sum()
    slope = sxy / sxx
    intercept = ym - slope * lm
    resid = ly - (intercept + slope * l)
    ss_res = (w * resid**2).sum()
    ss_tot = (w * (ly - ym) ** 2).sum()
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0
    return float(-slope) + 0.0, float(np.exp(intercept)), float(r2)


def mean_length(lengths, counts) -> float | None:
    """SP_mean = sum_l l SP_l / sum_l SP_l (None without paths)."""
    c = np.asarray(counts, dtype=np.float64)
    s = c.sum()
    return float((np.asarray(lengths) * c).sum() / s) if s else None


def at_least(lengths, counts, l0: int) -> int:
    """SP_{l >= l0} = sum of SP_l over l >= l0."""
    return int(np.asarray(counts)[np.asarray(lengths) >= l0].sum())


class StraightPaths(ContactMethod):
    """Straight path distribution.

    theta_c: cone angle in degrees (default 30, the thesis' choice); l_max: longest length
    counted (default 20); l0: lengths for SP_{l >= l0} (default 4 and 5); max_elements: memory
    budget (int32 entries) of the explicit path enumeration.

    Results: `lengths` (3 .. l_max), `counts` (SP_l), `lam`, `r2`, `amplitude`, `mean_length`,
    `at_least(l0)`, `exact`, `exact_up_to`, `enumerated`; with enumeration also `paths`
    (dict l -> (SP_l, l) particle ids, each chain once, written with the smaller end id first)
    and `particles` (ids of all particles in any path).
    """

    key = "straight_paths"

    def __init__(
        self,
        theta_c: float = 30.0,
        l_max: int = 20,
        tolerance: float = 0.01,
        diameter: float | None = None,
        l0=(4, 5),
        max_elements: int = 40_000_000,
        device: str = "auto",
    ):
        super().__init__(tolerance, diameter, device)
        if not np.isfinite(theta_c) or not 0 < theta_c < 180:
            raise InputError(
                f"straight path cone angle theta_c must lie in (0, 180) degrees, got {theta_c!r}"
            )
        if int(l_max) != l_max or l_max < 3:
            raise InputError(f"l_max must be an integer of at least 3, got {l_max!r}")
        self.theta_c = float(theta_c)
        self.l_max = int(l_max)
        self.l0 = tuple(int(v) for v in l0)
        self.max_elements = int(max_elements)

    # -- transitions -----------------------------------------------------------------------
    def _transitions(self, c: Pairs):
        """CSR of the transition graph over directed edges: e -> f."""
        D = c.directed
        deg = np.diff(D.ptr)
        cnt = deg[D.dst]
        e = np.repeat(np.arange(len(D), dtype=np.int64), cnt)
        f = ranges(D.ptr[D.dst], cnt)
        if e.size:
            u = D.vec / np.linalg.norm(D.vec, axis=1)[:, None]
            cos = np.einsum("ij,ij->i", u[e], u[f])
            keep = (D.dst[f] != D.src[e]) & (cos > math.cos(math.radians(self.theta_c)))
            e, f = e[keep], f[keep]
        ptr = np.zeros(len(D) + 1, dtype=np.int64)
        np.cumsum(np.bincount(e, minlength=len(D)), out=ptr[1:])
        return D, ptr, f

    def _safe_length(self, c: Pairs, structure: Structure) -> int:
        """Longest chain length (particles) for which no walk can revisit a particle."""
        loop = math.floor(180.0 / self.theta_c) + 2  # fewest bonds of a closed straight loop
        per = np.array(structure.box.periodic)
        if per.any() and len(c):
            wrap = math.ceil(float(np.min(structure.box.L[per])) / float(c.distances.max()) - 1e-12)
            loop = min(loop, max(wrap, 1))
        return max(loop, 2)

    def compute(self, structure: Structure, contacts: Pairs | None = None) -> StraightPaths:
        from scipy.sparse import csr_matrix

        c = self._contacts(structure, contacts)
        D, tptr, tsucc = self._transitions(c)
        E = len(D)
        lengths = np.arange(3, self.l_max + 1)
        # Transfer matrix bound on directed walks, w[e] = walks ending with edge e.
        bound = np.zeros(lengths.size, dtype=np.int64)
        if tsucc.size:
            src = np.repeat(np.arange(E, dtype=np.int64), np.diff(tptr))
            T = csr_matrix((np.ones(tsucc.size, dtype=np.int64), (tsucc, src)), shape=(E, E))
            w = np.ones(E, dtype=np.int64)
            for k in range(lengths.size):
                w = T @ w
                bound[k] = int(w.sum())
                if bound[k] == 0:
                    break
        need = int(np.sum(bound * lengths))
        self._exact_up_to = self._safe_length(c, structure)
        self._paths = None
        if need <= self.max_elements:
            directed = self._enumerate(D, tptr, tsucc, lengths)
            self._enumerated = True
            self._exact = True
        else:
            directed = bound
            self._enumerated = False
            self._exact = bool(self.l_max <= self._exact_up_to or np.all(bound[self._exact_up_to - 2 :] == 0))
            if not self._exact:
                warnings.warn(
                    f"straight paths: {need} path entries exceed the enumeration budget; SP_l for "
                    f"l > {self._exact_up_to} are transfer-matrix upper bounds (raise max_elements)",
                    stacklevel=2,
                )
        if np.any(directed % 2):
            raise RuntimeError("straight paths: odd number of directed paths (internal error)")
        self._lengths = lengths
        self._counts = directed // 2
        self._lam, self._amp, self._r2 = exponential_fit(lengths, self._counts)
        self._n_particles = structure.n
        self._computed = True
        return self

    def _enumerate(self, D, tptr, tsucc, lengths) -> np.ndarray:
        out = np.zeros(lengths.size, dtype=np.int64)
        paths: dict[int, np.ndarray] = {}
        # Length 2: every directed edge.
        seq = np.stack([D.src, D.dst], axis=1).astype(np.int32)
        last = np.arange(len(D), dtype=np.int64)
        for k, l in enumerate(lengths):
            cnt = tptr[last + 1] - tptr[last]
            rows = np.repeat(np.arange(last.size, dtype=np.int64), cnt)
            nxt = tsucc[ranges(tptr[last], cnt)]
            new = D.dst[nxt].astype(np.int32)
            old = seq[rows]
            keep = ~np.any(old == new[:, None], axis=1)
            seq = np.concatenate([old[keep], new[keep, None]], axis=1)
            last = nxt[keep]
            out[k] = seq.shape[0]
            canon = seq[:, 0] < seq[:, -1]
            paths[int(l)] = seq[canon]
            if seq.shape[0] == 0:
                break
        for l in lengths:
            paths.setdefault(int(l), np.zeros((0, int(l)), dtype=np.int32))
        self._paths = paths
        return out

    # -- results ---------------------------------------------------------------------------
    @property
    def lengths(self) -> np.ndarray:
        self._check()
        return self._lengths.copy()

    @property
    def counts(self) -> np.ndarray:
        """SP_l for l = 3 .. l_max."""
        self._check()
        return self._counts.copy()

    def count(self, l: int) -> int:
        self._check()
        return int(self._counts[l - 3]) if 3 <= l <= self.l_max else 0

    @property
    def lam(self) -> float | None:
        """Characteristic inverse path length lambda of SP_l ~ exp(-lambda l)."""
        self._check()
        return self._lam

    @property
    def amplitude(self) -> float | None:
        self._check()
        return self._amp

    @property
    def r2(self) -> float | None:
        self._check()
        return self._r2

    @property
    def mean_length(self) -> float | None:
        """SP_mean = sum l SP_l / sum SP_l (None without paths)."""
        self._check()
        return mean_length(self._lengths, self._counts)

    def at_least(self, l0: int) -> int:
        """SP_{l >= l0} = sum of SP_l over l0 <= l <= l_max."""
        self._check()
        return at_least(self._lengths, self._counts, l0)

    @property
    def exact(self) -> bool:
        self._check()
        return self._exact

    @property
    def exact_up_to(self) -> int:
        self._check()
        return self._exact_up_to

    @property
    def enumerated(self) -> bool:
        self._check()
        return self._enumerated

    @property
    def paths(self) -> dict[int, np.ndarray]:
        """l -> (SP_l, l) int32 particle ids of every path (needs enumeration)."""
        self._check()
        if self._paths is None:
            raise InputError(
                "straight paths were counted by transfer matrix only; raise max_elements to list them"
            )
        return {k: v.copy() for k, v in self._paths.items()}

    @property
    def particles(self) -> np.ndarray:
        """Sorted ids of all particles that lie in a straight path of any length >= 3."""
        p = self.paths
        ids = [v.ravel() for v in p.values() if v.size]
        return np.unique(np.concatenate(ids)) if ids else np.zeros(0, dtype=np.int32)

    def export(self, directory, structure: Structure, prefix: str = "", ids=None) -> list[Path]:
        """Write the particle ids of the paths (one tab-separated text file per length, one path
        a row) and the coordinates of all particles in any path
        (`<prefix>straight_path_particles.xyz`, thesis app. A.1 export options).

        ids: optional (N,) map from the analysed particle index to the id to write (e.g. the
        index in the input file when voids were dropped before the analysis).
        """
        from ..io.atomic import atomic_path
        from ..io.text import write_xyz

        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        idmap = np.arange(structure.n) if ids is None else np.asarray(ids, dtype=np.int64)
        if idmap.shape != (structure.n,):
            raise InputError(f"export: ids must map all {structure.n} analysed particles")
        written = []
        for l, paths in self.paths.items():
            p = d / f"{prefix}straight_paths_l{l:02d}.txt"
            with atomic_path(p) as tmp:
                np.savetxt(
                    tmp,
                    idmap[paths],
                    fmt="%d",
                    delimiter="\t",
                    header=f"straight paths of length {l}: particle ids",
                )
            written.append(p)
        p = d / f"{prefix}straight_path_particles.xyz"
        origin = np.asarray(structure.attrs.get("origin", np.zeros(3)), dtype=np.float64)
        write_xyz(p, structure.positions[self.particles] + origin)  # in the input file's frame
        written.append(p)
        return written

    def report(self) -> dict:
        self._check()
        return {
            "theta_c": self.theta_c,
            "l_max": self.l_max,
            "counts": {str(int(l)): int(v) for l, v in zip(self._lengths, self._counts, strict=True)},
            "lambda": self.lam,
            "r2": self.r2,
            "amplitude": self.amplitude,
            "mean_length": self.mean_length,
            "at_least": {str(l0): self.at_least(l0) for l0 in self.l0},
            "exact": self.exact,
            "n_particles_in_paths": int(self.particles.size) if self._paths is not None else None,
        }
