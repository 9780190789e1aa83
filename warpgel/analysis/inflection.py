"""Inflection point of z(q) and the scaling of z above it (thesis sec. 6.3, eqs. 6.4-6.9).

Method (noise-robust, two stages):

1. Locate. z(q) is resampled on a uniform q grid and differentiated with a Savitzky-Golay
   filter (local quadratic fits over ``window`` points, default about 7% of the curve, at
   least 7 points). The largest smoothed slope marks the transition.
2. Fit. Around that maximum, over the contiguous range where the smoothed slope exceeds
   ``frac`` (default 0.25) of its maximum, widened by half its width on each side, a
   logistic step on a linear background is least-squares fitted,

       z(q) = a + c (q - q0) + b / (1 + exp(-(q - q0) / w)),

   whose inflection lies exactly at q0 for any background slope c. Hence
   q_i = q0, z_i = a + b/2 and slope_i = dz/dq|_i = b / (4 w) + c. Standard errors come from
   the fit covariance. If the fit fails or its q0 leaves the fit window, the smoothed
   maximum (refined by a parabola through the three highest points) is reported instead and
   ``method`` says so.

Total volume fraction at the inflection (eq. 6.5): Phi_T,i = Phi_S (1 + q_i^3 n).
Above the inflection (eq. 6.9): (z - z_i) = A (Phi_T - Phi_T,i)^beta, fitted by nonlinear
least squares on the points with Phi_T - Phi_T,i in [dphi_min, dphi_max] (log-log linear fit
as start); R^2 is that of the linear-space fit.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import InputError


def phi_total(q, phi_s: float, n: float):
    """Total (structure + void) volume fraction, Phi_T = Phi_S (1 + q^3 n) (thesis eq. 6.5)."""
    return phi_s * (1.0 + np.asarray(q, dtype=np.float64) ** 3 * n)


def _logistic(q, a, b, c, q0, w):
    return a + c * (q - q0) + b / (1.0 + np.exp(-(q - q0) / w))


@dataclass(frozen=True)
class InflectionResult:
    """Inflection point of z(q): q_i, z_i, slope_i = dz/dq at q_i, with standard errors."""

    q_i: float
    z_i: float
    slope_i: float
    q_i_err: float
    z_i_err: float
    slope_i_err: float
    width: float  # logistic width w (transition half-width ~ 2 w)
    z_low: float  # fitted level below the step (at q_i - 4 w)
    z_high: float  # fitted level above the step (at q_i + 4 w)
    q_range: tuple  # (q_min, q_max) of the fit window
    method: str  # "logistic" or "smoothed-derivative"

    def phi_t(self, phi_s: float, n: float) -> float:
        """Phi_T,i of eq. 6.5."""
        return float(phi_total(self.q_i, phi_s, n))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["q_range"] = list(self.q_range)
        return d


@dataclass(frozen=True)
class PowerLawResult:
    """(z - z_i) = amplitude (Phi_T - Phi_T,i)^beta above the inflection (eq. 6.9)."""

    beta: float
    beta_err: float
    amplitude: float
    r2: float
    n_points: int
    dphi_range: tuple

    def to_dict(self) -> dict:
        d = asdict(self)
        d["dphi_range"] = list(self.dphi_range)
        return d


def _clean(q, z):
    q = np.asarray(q, dtype=np.float64).ravel()
    z = np.asarray(z, dtype=np.float64).ravel()
    if q.shape != z.shape:
        raise InputError(f"q and z must have the same length, got {q.size} and {z.size}")
    ok = np.isfinite(q) & np.isfinite(z)
    q, z = q[ok], z[ok]
    order = np.argsort(q, kind="stable")
    q, z = q[order], z[order]
    # merge repeated q values (mean z)
    uq, inv = np.unique(q, return_inverse=True)
    if uq.size != q.size:
        z = np.bincount(inv, weights=z) / np.bincount(inv)
        q = uq
    return q, z


def smoothed_slope(q, z, window: int | None = None):
    """(q_grid, z_smooth, dz/dq) from a Savitzky-Golay filter on a uniform resampling of z(q)."""
    from scipy.signal import savgol_filter

    q, z = _clean(q, z)
    m = q.size
    if m < 7:
        raise InputError(f"inflection analysis needs at least 7 points of z(q), got {m}")
    grid = np.linspace(q[0], q[-1], m)
    zg = np.interp(grid, q, z)
    if window is None:
        window = max(7, int(round(0.07 * m)))
    window = int(window)
    if window % 2 == 0:
        window += 1
    window = min(window, m if m % 2 else m - 1)
    if window < 5:
        raise InputError("smoothing window must cover at least 5 points")
    h = grid[1] - grid[0]
    zs = savgol_filter(zg, window, 2)
    dz = savgol_filter(zg, window, 2, deriv=1, delta=h)
    return grid, zs, dz


def _slope_peak(grid, dz, frac: float):
    """Index k of the largest smoothed slope, the window [lo, hi] around it where the slope
    stays above frac x the peak, and the peak position refined by a parabola through the
    top three points (the smoothed-derivative estimate of q_i)."""
    k = int(np.argmax(dz))
    peak = dz[k]
    if not peak > 0:
        raise InputError("z(q) does not rise: no inflection point")
    lo = k
    while lo > 0 and dz[lo - 1] >= frac * peak:
        lo -= 1
    hi = k
    while hi < grid.size - 1 and dz[hi + 1] >= frac * peak:
        hi += 1
    shift = 0.0
    if 0 < k < grid.size - 1:
        y0, y1, y2 = dz[k - 1], dz[k], dz[k + 1]
        den = y0 - 2 * y1 + y2
        shift = float(np.clip(0.5 * (y0 - y2) / den, -1, 1)) if den < 0 else 0.0
    return k, lo, hi, grid[k] + shift * (grid[1] - grid[0])


def find_inflection(q, z, *, window: int | None = None, frac: float = 0.25) -> InflectionResult:
    """Inflection point of a step-shaped z(q) (see the module docstring for the method)."""
    from scipy.optimize import curve_fit

    if not (0 < frac < 1):
        raise InputError(f"frac must be in (0, 1), got {frac}")
    q, z = _clean(q, z)
    grid, zs, dz = smoothed_slope(q, z, window)
    k, lo, hi, q_sd = _slope_peak(grid, dz, frac)
    peak, h = dz[k], grid[1] - grid[0]
    span = grid[hi] - grid[lo]
    qa, qb = grid[lo] - 0.5 * span, grid[hi] + 0.5 * span
    sel = (q >= qa) & (q <= qb)
    fallback = InflectionResult(
        q_i=float(q_sd),
        z_i=float(np.interp(q_sd, grid, zs)),
        slope_i=float(peak),
        q_i_err=float(h),
        z_i_err=math.nan,
        slope_i_err=math.nan,
        width=float(span / 4),
        z_low=float(np.interp(qa, grid, zs)),
        z_high=float(np.interp(qb, grid, zs)),
        q_range=(float(qa), float(qb)),
        method="smoothed-derivative",
    )
    if np.count_nonzero(sel) < 6:
        return fallback
    qs, zz = q[sel], z[sel]
    z_lo, z_hi = float(np.interp(qa, grid, zs)), float(np.interp(qb, grid, zs))
    b0 = max(z_hi - z_lo, 1e-6)
    w0 = max(b0 / (4 * peak), h)
    p0 = [z_lo, b0, 0.0, q_sd, w0]
    try:
        popt, pcov = curve_fit(
            _logistic,
            qs,
            zz,
            p0=p0,
            maxfev=20000,
            bounds=([-np.inf, 0.0, -np.inf, qa, h / 10], [np.inf, np.inf, np.inf, qb, 2 * (qb - qa)]),
        )
    except (RuntimeError, ValueError):
        return fallback
    a, b, c, q0, w = popt
    if not (qa < q0 < qb) or not np.all(np.isfinite(popt)):
        return fallback
    err = np.sqrt(np.clip(np.diag(pcov), 0, np.inf)) if np.all(np.isfinite(pcov)) else np.full(5, np.nan)
    # slope and z_i errors by linear propagation
    J_s = np.array([0.0, 1 / (4 * w), 1.0, 0.0, -b / (4 * w * w)])
    J_z = np.array([1.0, 0.5, 0.0, 0.0, 0.0])
    s_err = float(np.sqrt(max(J_s @ pcov @ J_s, 0.0))) if np.all(np.isfinite(pcov)) else math.nan
    z_err = float(np.sqrt(max(J_z @ pcov @ J_z, 0.0))) if np.all(np.isfinite(pcov)) else math.nan
    return InflectionResult(
        q_i=float(q0),
        z_i=float(a + 0.5 * b),
        slope_i=float(b / (4 * w) + c),
        q_i_err=float(err[3]),
        z_i_err=z_err,
        slope_i_err=s_err,
        width=float(w),
        z_low=float(_logistic(q0 - 4 * w, *popt)),
        z_high=float(_logistic(q0 + 4 * w, *popt)),
        q_range=(float(qa), float(qb)),
        method="logistic",
    )


def fit_power_law(
    phi_t, z, phi_t_i: float, z_i: float, *, dphi_min: float = 0.0, dphi_max: float | None = None
) -> PowerLawResult:
    """Fit (z - z_i) = A (Phi_T - Phi_T,i)^beta over dphi_min < Phi_T - Phi_T,i <= dphi_max."""
    from scipy.optimize import curve_fit

    x = np.asarray(phi_t, dtype=np.float64).ravel() - float(phi_t_i)
    y = np.asarray(z, dtype=np.float64).ravel() - float(z_i)
    hi = np.inf if dphi_max is None else float(dphi_max)
    sel = np.isfinite(x) & np.isfinite(y) & (x > max(dphi_min, 0.0)) & (x <= hi) & (y > 0)
    if np.count_nonzero(sel) < 4:
        raise InputError(
            f"power-law fit needs at least 4 points above the inflection, got {int(np.count_nonzero(sel))}"
        )
    xs, ys = x[sel], y[sel]
    lb, la = np.polyfit(np.log(xs), np.log(ys), 1)
    try:
        popt, pcov = curve_fit(lambda t, A, beta: A * t**beta, xs, ys, p0=[math.exp(la), lb], maxfev=20000)
        A, beta = popt
        beta_err = float(math.sqrt(max(pcov[1, 1], 0.0))) if np.all(np.isfinite(pcov)) else math.nan
    except (RuntimeError, ValueError):
        A, beta, beta_err = math.exp(la), lb, math.nan
    resid = ys - A * xs**beta
    ss_tot = float(np.sum((ys - ys.mean()) ** 2))
    r2 = 1.0 - float(np.sum(resid**2)) / ss_tot if ss_tot > 0 else math.nan
    return PowerLawResult(
        beta=float(beta),
        beta_err=beta_err,
        amplitude=float(A),
        r2=r2,
        n_points=int(xs.size),
        dphi_range=(float(xs.min()), float(xs.max())),
    )


def analyze_z_of_q(
    q,
    z,
    phi_s: float,
    n: float,
    *,
    window: int | None = None,
    frac: float = 0.25,
    dphi_min: float = 0.0,
    dphi_max: float | None = None,
) -> dict:
    """Inflection point, Phi_T,i and the eq. 6.9 power law of one z(q) curve, as a dict.

    Keys: q_i, z_i, slope_i (+ _err), phi_T_i, q_i_n13 (= q_i n^(1/3)), slope_i_n13
    (= slope_i n^(1/3)), beta, beta_err, beta_r2, method. beta is NaN when too few points
    lie above the inflection.
    """
    inf = find_inflection(q, z, window=window, frac=frac)
    pt = phi_total(q, phi_s, n)
    out = {
        "q_i": inf.q_i,
        "z_i": inf.z_i,
        "slope_i": inf.slope_i,
        "q_i_err": inf.q_i_err,
        "z_i_err": inf.z_i_err,
        "slope_i_err": inf.slope_i_err,
        "phi_T_i": inf.phi_t(phi_s, n),
        "q_i_n13": inf.q_i * n ** (1 / 3),
        "slope_i_n13": inf.slope_i * n ** (1 / 3),
        "inflection_method": inf.method,
        "inflection_width": inf.width,
    }
    try:
        pl = fit_power_law(pt, z, out["phi_T_i"], inf.z_i, dphi_min=dphi_min, dphi_max=dphi_max)
        out.update(beta=pl.beta, beta_err=pl.beta_err, beta_r2=pl.r2, beta_points=pl.n_points)
    except InputError:
        out.update(beta=math.nan, beta_err=math.nan, beta_r2=math.nan, beta_points=0)
    return out


@dataclass
class KinkLawResult:
    """y = a ln(min(Kn, Kc)) + b (log_y: ln y = ...): a logarithmic (power) law below the
    kink Kc and a plateau above it, the form of thesis eqs. 6.10-6.11 and Figs. 6.7-6.8."""

    a: float  # slope per ln Kn (exponent if log_y)
    b: float  # intercept at Kn = 1 (ln of the prefactor if log_y)
    kc: float  # kink Kn_c
    plateau: float  # y for Kn >= Kc
    rms: float  # rms residual (in y, or in ln y if log_y)
    log_y: bool = False

    def __call__(self, kn):
        v = self.a * np.log(np.minimum(np.asarray(kn, dtype=float), self.kc)) + self.b
        return np.exp(v) if self.log_y else v

    def to_dict(self) -> dict:
        return asdict(self)


def fit_kink_law(kn, y, *, log_y: bool = False, grid: int = 400) -> KinkLawResult:
    """Least-squares fit of y = a ln(min(Kn, Kc)) + b (continuous at Kc) to points (Kn, y).

    For each Kc of a log-spaced grid spanning the data the model is linear in (a, b); the Kc
    with the smallest residual wins. log_y fits ln y instead (a power law y = e^b Kn^a below
    Kc). Needs at least two points below the kink and one above, i.e. >= 3 distinct Kn."""
    kn = np.asarray(kn, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(kn) & np.isfinite(y) & (kn > 0) & ((y > 0) if log_y else True)
    kn, y = kn[ok], y[ok]
    if np.unique(kn).size < 3:
        raise InputError("a kink law needs values at three or more distinct Kn")
    t = np.log(y) if log_y else y
    lk = np.log(kn)
    ks = np.unique(lk)
    best = None
    for lc in np.linspace(ks[1], ks[-2], grid):  # two distinct Kn at or below, one above
        x = np.minimum(lk, lc)
        A = np.column_stack([x, np.ones_like(x)])
        (a, b), *_ = np.linalg.lstsq(A, t, rcond=None)
        r = float(np.sqrt(np.mean((A @ np.array([a, b]) - t) ** 2)))
        if best is None or r < best[0] - 1e-15:
            best = (r, float(a), float(b), float(lc))
    r, a, b, lc = best
    plateau = a * lc + b
    return KinkLawResult(a, b, float(np.exp(lc)), float(np.exp(plateau) if log_y else plateau), r, log_y)
