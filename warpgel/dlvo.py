"""DLVO pair interaction of equal spheres (thesis eq. 3.1-3.3), with a regularised primary minimum.

V_dlvo(r) = V_vdw(r) + V_el(r) of the centre distance r [m] (SI throughout, energies in J,
forces in N, positive force = repulsion):

    V_vdw(r) = -A_H/12 [d0^2/(r^2 - d0^2) + d0^2/r^2 + 2 ln((r^2 - d0^2)/r^2)]        (3.1)
    V_el(r)  = pi eps_r eps_0 [4 kB T/(z e) tanh(z e Psi/(4 kB T))]^2 d0 exp(-kappa (r - d0))  (3.2)
    kappa    = sqrt(2 e^2 I / (eps_r eps_0 kB T)), I in ions per m^3                     (3.3)

The van der Waals force in closed form is F_vdw = -A_H d0^6 / (6 r^3 (r^2 - d0^2)^2).

Regularisation (the vdW term diverges at contact, r -> d0): below the surface gap
``min_gap`` (h = r - d0 < h_cap, default 0.005 d0) the vdW term is continued linearly, i.e.
the attraction is capped at F_vdw(d0 + h_cap) and the potential stays C1. Overlapping pairs
(r < d0) additionally feel the linear contact spring of the DEM engine, 1/2 K (d0 - r)^2,
when ``contact_stiffness`` K [N/m] is given. In the Brownian dynamics a pair whose gap falls
below the bonding gap (= h_cap by default) has reached the primary minimum and becomes an
irreversible contact bond; bonded pairs feel the bond spring only (see docs/brownian.md),
so the capped part of the potential acts on a pair at most during the single step that
carries it across h_cap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.constants import Avogadro, Boltzmann, elementary_charge, epsilon_0

from .errors import InputError

KB = Boltzmann
E = elementary_charge


def kappa_from_ionic_strength(
    ionic_strength: float, epsilon_r: float = 81.0, temperature: float = 293.0, valency: int = 1
) -> float:
    """Inverse Debye length kappa [1/m] from the ionic strength [mol/l] (thesis eq. 3.3).

    Eq. 3.3 is written for a monovalent salt; for valency z the charge e becomes z e.
    """
    if not (ionic_strength > 0 and math.isfinite(ionic_strength)):
        raise InputError(f"ionic strength must be finite and > 0 mol/l, got {ionic_strength}")
    n = ionic_strength * 1000.0 * Avogadro  # ions per m^3
    q = valency * E
    return math.sqrt(2.0 * q * q * n / (epsilon_r * epsilon_0 * KB * temperature))


def ionic_strength_from_kappa(
    kappa: float, epsilon_r: float = 81.0, temperature: float = 293.0, valency: int = 1
) -> float:
    """Inverse of kappa_from_ionic_strength: ionic strength [mol/l] for kappa [1/m]."""
    q = valency * E
    return kappa * kappa * epsilon_r * epsilon_0 * KB * temperature / (2.0 * q * q) / (1000.0 * Avogadro)


@dataclass(frozen=True)
class Extrema:
    """Local extrema of V_dlvo outside the capped range (all energies in kT, r in m).

    barrier: V_max - V_sec (the thesis' Delta E), 0 when there is no barrier (nan fields).
    """

    r_max: float
    v_max: float
    r_sec: float
    v_sec: float

    @property
    def exists(self) -> bool:
        return math.isfinite(self.r_max)

    @property
    def barrier(self) -> float:
        return self.v_max - self.v_sec if self.exists else 0.0


@dataclass
class DLVO:
    """DLVO interaction of two equal spheres (thesis Table 3.2 defaults, SI units).

    hamaker A_H [J]; diameter d0 [m]; epsilon_r [-]; temperature T [K]; valency z [-];
    kappa [1/m] (or ionic_strength [mol/l], which then replaces kappa via eq. 3.3);
    surface_potential Psi [V]; min_gap: surface gap h_cap [m] below which the vdW attraction
    is capped (default 0.005 d0); contact_stiffness: pair contact stiffness K [N/m] of the
    repulsion of overlapping unbonded pairs (None: not part of energy()/force()).
    """

    hamaker: float = 4.76e-20
    diameter: float = 0.5e-6
    epsilon_r: float = 81.0
    temperature: float = 293.0
    valency: int = 1
    kappa: float | None = 1e8
    surface_potential: float = 15e-3
    ionic_strength: float | None = None
    min_gap: float | None = None
    contact_stiffness: float | None = None
    _ext: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.ionic_strength is not None:
            self.kappa = kappa_from_ionic_strength(
                self.ionic_strength, self.epsilon_r, self.temperature, self.valency
            )
        if self.min_gap is None:
            self.min_gap = 0.005 * self.diameter
        self.validate()

    # ------------------------------------------------------------------ parameters
    def validate(self) -> None:
        def pos(name, allow_zero=False):
            v = getattr(self, name)
            ok = v is not None and math.isfinite(v) and (v >= 0 if allow_zero else v > 0)
            if not ok:
                raise InputError(f"DLVO {name} must be finite and {'>=' if allow_zero else '>'} 0, got {v}")

        pos("hamaker", allow_zero=True)
        pos("diameter")
        pos("epsilon_r")
        pos("temperature")
        pos("kappa")
        pos("min_gap")
        if not (isinstance(self.valency, int | np.integer) and self.valency >= 1):
            raise InputError(f"ion valency must be a positive integer, got {self.valency}")
        if not (math.isfinite(self.surface_potential) and self.surface_potential >= 0):
            raise InputError(f"surface potential must be finite and >= 0 V, got {self.surface_potential}")
        if self.min_gap >= 0.1 * self.diameter:
            raise InputError(f"min_gap {self.min_gap:.3g} m must be below 0.1 d0")
        if self.contact_stiffness is not None:
            pos("contact_stiffness")

    def replace(self, **changes) -> DLVO:
        """A copy with some parameters changed (e.g. surface_potential, kappa)."""
        d = self.to_dict()
        d.pop("debye_length", None)
        d.pop("kT", None)
        if "kappa" in changes:
            d["ionic_strength"] = None
        d.update(changes)
        return DLVO(**d)

    def to_dict(self) -> dict:
        return {
            "hamaker": self.hamaker,
            "diameter": self.diameter,
            "epsilon_r": self.epsilon_r,
            "temperature": self.temperature,
            "valency": int(self.valency),
            "kappa": self.kappa,
            "surface_potential": self.surface_potential,
            "ionic_strength": self.ionic_strength,
            "min_gap": self.min_gap,
            "contact_stiffness": self.contact_stiffness,
            "debye_length": self.debye_length,
            "kT": self.kT,
        }

    @property
    def kT(self) -> float:
        """Thermal energy kB T [J]."""
        return KB * self.temperature

    @property
    def debye_length(self) -> float:
        """1 / kappa [m]."""
        return 1.0 / self.kappa

    @property
    def el_prefactor(self) -> float:
        """V_el at contact [J]: pi eps_r eps_0 [4 kT/(z e) tanh(z e Psi / 4 kT)]^2 d0."""
        ze = self.valency * E
        phi = 4.0 * self.kT / ze * math.tanh(ze * self.surface_potential / (4.0 * self.kT))
        return math.pi * self.epsilon_r * epsilon_0 * phi * phi * self.diameter

    # ------------------------------------------------------------------ pair terms
    def _r(self, r) -> np.ndarray:
        r = np.asarray(r, dtype=np.float64)
        if np.any(~np.isfinite(r)) or np.any(r <= 0):
            raise InputError("centre distances must be finite and > 0")
        return r

    def vdw_energy(self, r, regularised: bool = True) -> np.ndarray:
        """Van der Waals energy [J] (eq. 3.1); capped below the gap min_gap if regularised."""
        r = self._r(r)
        d = self.diameter
        if not regularised:
            with np.errstate(invalid="ignore", divide="ignore"):
                return _vdw_energy(r, d, self.hamaker)
        rc = d + self.min_gap
        re = np.maximum(r, rc)
        v = _vdw_energy(re, d, self.hamaker)
        fc = _vdw_force(rc, d, self.hamaker)  # < 0
        return np.where(r < rc, v + fc * (rc - r), v)

    def vdw_force(self, r, regularised: bool = True) -> np.ndarray:
        """Van der Waals force [N] (+ repulsive), -dV_vdw/dr; constant below min_gap if regularised."""
        r = self._r(r)
        d = self.diameter
        if not regularised:
            with np.errstate(invalid="ignore", divide="ignore"):
                return _vdw_force(r, d, self.hamaker)
        return _vdw_force(np.maximum(r, d + self.min_gap), d, self.hamaker)

    def el_energy(self, r) -> np.ndarray:
        """Double-layer energy [J] (eq. 3.2)."""
        r = self._r(r)
        return self.el_prefactor * np.exp(-self.kappa * (r - self.diameter))

    def el_force(self, r) -> np.ndarray:
        """Double-layer force [N] (+ repulsive)."""
        return self.kappa * self.el_energy(r)

    def contact_energy(self, r) -> np.ndarray:
        r = self._r(r)
        if self.contact_stiffness is None:
            return np.zeros_like(r)
        u = np.maximum(self.diameter - r, 0.0)
        return 0.5 * self.contact_stiffness * u * u

    def contact_force(self, r) -> np.ndarray:
        r = self._r(r)
        if self.contact_stiffness is None:
            return np.zeros_like(r)
        return self.contact_stiffness * np.maximum(self.diameter - r, 0.0)

    def energy(self, r, regularised: bool = True) -> np.ndarray:
        """Pair energy V [J] of the centre distance r [m] (vectorised).

        regularised=False gives the bare eq. 3.1 + 3.2 (nan/inf for r <= d0).
        """
        v = self.vdw_energy(r, regularised) + self.el_energy(r)
        return v + self.contact_energy(r) if regularised else v

    def force(self, r, regularised: bool = True) -> np.ndarray:
        """Pair force F = -dV/dr [N] along the centre line, positive = repulsive."""
        f = self.vdw_force(r, regularised) + self.el_force(r)
        return f + self.contact_force(r) if regularised else f

    def energy_kT(self, r, regularised: bool = True) -> np.ndarray:
        return self.energy(r, regularised) / self.kT

    # ------------------------------------------------------------------ landscape
    def extrema(self) -> Extrema:
        """Barrier maximum and secondary minimum of the bare potential beyond the cap (kT, m).

        Searched on h in (min_gap, 2 d0); for a monotonic potential (e.g. Psi = 0) the fields
        are nan and barrier is 0.
        """
        key = ("ext",)
        if key in self._ext:
            return self._ext[key]
        from scipy.optimize import brentq

        d = self.diameter
        h = d * np.geomspace(self.min_gap / d, 2.0, 20001)
        r = d + h
        f = self.force(r, regularised=False)
        sign = np.sign(f)
        idx = np.flatnonzero(sign[:-1] != sign[1:])
        roots = []
        for k in idx:
            rr = brentq(
                lambda x: float(self.force(x, regularised=False)), r[k], r[k + 1], xtol=1e-16 * d, rtol=1e-14
            )
            roots.append((rr, f[k]))
        r_max = v_max = r_sec = v_sec = math.nan
        for rr, fk in roots:
            # going outward, the force turns from attractive (-) to repulsive (+) at the maximum
            if fk < 0 and math.isnan(r_max):
                r_max = rr
                v_max = float(self.energy_kT(rr, regularised=False))
            elif fk > 0 and math.isfinite(r_max) and math.isnan(r_sec):
                r_sec = rr
                v_sec = float(self.energy_kT(rr, regularised=False))
        if math.isnan(r_sec):
            r_max = v_max = math.nan
        out = Extrema(r_max, v_max, r_sec, v_sec)
        self._ext[key] = out
        return out

    def barrier_height(self) -> float:
        """Energy barrier Delta E = V_max - V_secondary [kT] (thesis Fig. 3.7); 0 if none."""
        return self.extrema().barrier

    def secondary_minimum(self) -> tuple[float, float] | None:
        """(r [m], depth V(r) [kT]) of the secondary minimum, or None when there is none."""
        e = self.extrema()
        return (e.r_sec, e.v_sec) if e.exists else None

    def commitment_gap(self, n_kT: float = 10.0) -> float:
        """Largest surface gap h [m] below which a pair is committed to the primary minimum.

        A pair at gap h is committed when V(h) lies n_kT below the highest energy between it
        and infinity (the barrier top, or 0 for a barrier-free potential): escaping is then
        less likely than exp(-n_kT). The time step must resolve the potential above this gap;
        the bonding gap must lie below it. Returns 0 when no gap above min_gap qualifies.
        """
        d = self.diameter
        h = d * np.geomspace(self.min_gap / d, 1.0, 20001)
        v = self.energy_kT(d + h, regularised=False)
        top = np.maximum.accumulate(np.maximum(v[::-1], 0.0))[::-1]  # max over [h, inf)
        ok = v <= top - n_kT
        if not ok[0]:
            return 0.0
        k = np.flatnonzero(~ok)
        return float(h[k[0] - 1]) if len(k) else float(h[-1])

    def max_force(self, gap_from: float, r_cut: float | None = None) -> float:
        """Largest |F| [N] of the regularised potential on gaps h in [gap_from, r_cut - d0]."""
        d = self.diameter
        r_cut = 1.5 * d if r_cut is None else r_cut
        h = np.geomspace(max(gap_from, 1e-6 * d), max(r_cut - d, 2 * gap_from), 4001)
        return float(np.max(np.abs(self.force(d + h))))

    def cutoff(self, tol_kT: float = 0.01, minimum: float = 1.5) -> float:
        """Centre-distance cutoff [m]: at least `minimum` d0 and where |V_el| < tol_kT kT."""
        d = self.diameter
        p = self.el_prefactor / self.kT
        r = minimum * d
        if p > tol_kT:
            r = max(r, d + math.log(p / tol_kT) / self.kappa)
        return r

    def summary(self) -> dict:
        """Landscape numbers in kT and d0 units (for reports)."""
        e = self.extrema()
        d = self.diameter
        return {
            "surface_potential_mV": self.surface_potential * 1e3,
            "kappa": self.kappa,
            "barrier_kT": e.barrier,
            "r_max_d0": e.r_max / d,
            "v_max_kT": e.v_max,
            "r_secondary_d0": e.r_sec / d,
            "v_secondary_kT": e.v_sec,
            "el_contact_kT": self.el_prefactor / self.kT,
            "commitment_gap_d0": self.commitment_gap() / d,
        }


def _vdw_energy(r, d, a):
    d2 = d * d
    s = (r - d) * (r + d)  # r^2 - d0^2 without cancellation
    r2 = r * r
    return -a / 12.0 * (d2 / s + d2 / r2 + 2.0 * np.log(s / r2))


def _vdw_force(r, d, a):
    s = (r - d) * (r + d)
    d3 = d * d * d
    return -a * d3 * d3 / (6.0 * r * r * r * s * s)
