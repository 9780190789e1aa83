"""Brownian dynamics on the DEM engine: DLVO force term, overdamped Langevin integrator, time step.

Engine hooks (docs/engine.md): ``sim.add_force(DLVOForce(sim, dlvo))`` adds the DLVO pair force
of unbonded candidates (and turns pairs reaching the primary minimum into contact bonds);
``sim.integrator = BrownianIntegrator(sim)`` replaces the DEM leapfrog by

    dx = F / (6 pi eta a) dt + sqrt(2 D dt) xi,   D = kB T / (6 pi eta a)

(free-draining: every particle, bonded or not, has its own Stokes drag and noise). Bonds are the
engine's contact bonds: a linear normal spring of pair stiffness K at rest length d0 (tension
and compression), no tangential stiffness by default (central bonds: bonded particles may roll
and slide around each other, as under the central DLVO potential). Explicit Euler of a bond is
stable for K dt / gamma < 1 / z_max; ``bond_stiffness(dt)`` uses K = gamma / (16 dt).

Time step (``time_step``): the 3-D RMS Brownian step sqrt(6 D dt) and the deterministic drift
|F| dt / gamma of the strongest force a pair can still escape from must both stay below
resolution / kappa (default 0.1 / kappa). "Can still escape" = gaps above the commitment gap
(DLVO.commitment_gap: 10 kT below the highest energy outward) when bonding is on, and gaps
where V <= 10 kT when it is off. Settings that cannot resolve the potential raise InputError.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import warp as wp

from .dlvo import DLVO, KB
from .errors import InputError

ETA_WATER = 1e-3  # Pa s
BOND_FACTOR = 1.0 / 16.0  # K dt / gamma


def _kernels():
    from .kernels import brownian

    return brownian


def drag(radius: float, viscosity: float = ETA_WATER) -> float:
    """Stokes drag coefficient 6 pi eta a [kg/s]."""
    return 6.0 * math.pi * viscosity * radius


def diffusion_coefficient(radius: float, temperature: float = 293.0, viscosity: float = ETA_WATER) -> float:
    """Stokes-Einstein D = kB T / (6 pi eta a) [m^2/s]."""
    return KB * temperature / drag(radius, viscosity)


def bond_stiffness(
    dt: float, radius: float, viscosity: float = ETA_WATER, factor: float = BOND_FACTOR
) -> float:
    """Pair bond stiffness K [N/m] with K dt / gamma = factor (explicit-Euler stability margin)."""
    return factor * drag(radius, viscosity) / dt


def rotational_drag(radius: float, viscosity: float = ETA_WATER) -> float:
    """Stokes rotational drag coefficient 8 pi eta a^3 [N m s]."""
    return 8.0 * math.pi * viscosity * radius**3


def bending_stiffness(
    dt: float, radius: float, viscosity: float = ETA_WATER, factor: float = BOND_FACTOR
) -> float:
    """Bond bending stiffness k_r [N m / rad] with k_r dt / (8 pi eta a^3) = factor."""
    return factor * rotational_drag(radius, viscosity) / dt


@dataclass(frozen=True)
class TimeStep:
    """The time-step choice and its reasons (SI)."""

    dt: float
    dt_diffusion: float  # sqrt(6 D dt) = resolution / kappa
    dt_drift: float  # max|F| dt / gamma = resolution / kappa
    limited_by: str
    kappa: float
    resolution: float  # fraction of the Debye length per step
    resolved_gap: float  # smallest surface gap whose force is resolved [m]
    max_force: float  # strongest resolved force [N]
    rms_step: float  # sqrt(6 D dt) at dt [m]
    max_drift: float  # max_force dt / gamma at dt [m]
    diffusion: float  # D [m^2/s]

    def to_dict(self) -> dict:
        return asdict(self)

    def describe(self) -> str:
        return (
            f"dt = {self.dt:.4g} s ({self.limited_by}-limited): RMS step {self.rms_step * 1e9:.3g} nm, "
            f"drift {self.max_drift * 1e9:.3g} nm, Debye length {1e9 / self.kappa:.3g} nm, "
            f"resolved down to a gap of {self.resolved_gap * 1e9:.3g} nm"
        )


def resolved_gap(model: DLVO, bonding: bool, n_kT: float = 10.0) -> float:
    """Smallest surface gap [m] whose force the time step must resolve (see module doc)."""
    d = model.diameter
    if bonding:
        g = model.commitment_gap(n_kT)
        return max(g, model.min_gap)
    h = d * np.geomspace(model.min_gap / d, 1.0, 4001)
    v = model.energy_kT(d + h)
    above = np.flatnonzero(v > n_kT)
    return float(h[above[-1] + 1]) if len(above) and above[-1] + 1 < len(h) else float(model.min_gap)


def time_step(
    models,
    radius: float,
    *,
    viscosity: float = ETA_WATER,
    bonding: bool = True,
    resolution: float = 0.1,
    n_kT: float = 10.0,
    r_cut: float | None = None,
    dt: float | None = None,
) -> TimeStep:
    """Largest time step resolving every potential in `models` (a DLVO or a list, e.g. a ramp).

    With dt given, check it instead and raise InputError when it is too large.
    """
    models = [models] if isinstance(models, DLVO) else list(models)
    if not models:
        raise InputError("time_step needs at least one DLVO model")
    if not (0 < resolution <= 1):
        raise InputError(f"resolution must be in (0, 1], got {resolution}")
    temps = {m.temperature for m in models}
    T = max(temps)
    gamma = drag(radius, viscosity)
    D = KB * T / gamma
    kappa = max(m.kappa for m in models)
    ell = resolution / kappa
    dt_diff = ell * ell / (6.0 * D)
    dt_drift = math.inf
    fmax, gap_min = 0.0, math.inf
    for m in models:
        if bonding and m.hamaker > 0 and m.commitment_gap(n_kT) < m.min_gap:
            e = m.extrema()
            raise InputError(
                f"cannot resolve bonding at Psi = {m.surface_potential * 1e3:.4g} mV, "
                f"kappa = {m.kappa:.4g} 1/m: "
                f"the barrier (at h = {(e.r_max - m.diameter) * 1e9 if e.exists else float('nan'):.3g} nm) "
                f"lies too close to contact for the bonding gap {m.min_gap * 1e9:.3g} nm; lower min_gap"
            )
        g = resolved_gap(m, bonding and m.hamaker > 0, n_kT)
        rc = r_cut if r_cut is not None else m.cutoff()
        f = m.max_force(g, rc)
        ell_m = resolution / m.kappa
        if f > 0:
            dtd = ell_m * gamma / f
            if dtd < dt_drift:
                dt_drift, fmax = dtd, f
        gap_min = min(gap_min, g)
    dt_max = min(dt_diff, dt_drift)
    limited = "diffusion" if dt_diff <= dt_drift else "drift"
    if dt is not None:
        dt = float(dt)
        if not (dt > 0 and math.isfinite(dt)):
            raise InputError(f"time step must be finite and > 0, got {dt}")
        if dt > dt_max * (1 + 1e-9):
            raise InputError(
                f"time step {dt:.4g} s is too large for kappa = {kappa:.4g} 1/m: the largest step that "
                f"resolves the potential is {dt_max:.4g} s (RMS step sqrt(6 D dt) and drift |F| dt / gamma "
                f"<= {resolution:g} / kappa)"
            )
    else:
        dt = dt_max
    return TimeStep(
        dt=dt,
        dt_diffusion=dt_diff,
        dt_drift=dt_drift,
        limited_by=limited,
        kappa=kappa,
        resolution=resolution,
        resolved_gap=gap_min,
        max_force=fmax,
        rms_step=math.sqrt(6.0 * D * dt),
        max_drift=fmax * dt / gamma,
        diffusion=D,
    )


def simulation(
    structure,
    *,
    dt: float,
    bond_k: float,
    bond_shear_k: float = 0.0,
    reach: float = 0.0,
    skin: float | None = None,
    capacity: int = 64,
    contacts: int = 16,
    device: str = "auto",
    graph: bool = True,
    seed: int = 0,
    density: float = 3690.0,
):
    """An engine Simulation set up for Brownian dynamics.

    bond_k: pair stiffness K [N/m] of bonds and of the contact repulsion (per-particle kn = 2K,
    so the series value is K); bond_shear_k: tangential pair stiffness (0 = central bonds).
    Inertia plays no role in overdamped dynamics; masses are scaled (density_scaling) so that
    the engine's inertial time-step check accepts dt, and the scaling is reported in info().
    """
    from .engine import ContactModel, Simulation

    if not (bond_k > 0 and math.isfinite(bond_k)):
        raise InputError(f"bond stiffness must be finite and > 0 N/m, got {bond_k}")
    if bond_shear_k < 0:
        raise InputError(f"bond shear stiffness must be >= 0 N/m, got {bond_shear_k}")
    r = structure.radii
    kn, ks = 2.0 * bond_k, 2.0 * bond_shear_k
    m_min = float(np.min(density * 4.0 / 3.0 * np.pi * r**3))
    scale = max(1.0, 1.05 * dt * dt * max(kn, 2.5 * ks) / m_min)
    model = ContactModel(kn=kn, ks=ks, density=density, friction=0.0, damping=0.0)
    return Simulation(
        structure,
        model,
        device=device,
        dt=dt,
        skin=skin,
        reach=reach,
        capacity=capacity,
        contacts=contacts,
        density_scaling=scale,
        graph=graph,
        seed=seed,
    )


def rebuild_skin(diffusion: float, dt: float, n: int, *, steps: int = 250, minimum: float = 0.0) -> float:
    """Neighbour skin [m] such that candidate rebuilds come about every `steps` steps.

    The engine rebuilds when any particle moved more than skin / 2 since the last rebuild.
    Over k free Brownian steps the largest of N displacements is about
    c_N sqrt(2 D k dt), with c_N the (1 - 1/N) quantile of a chi distribution with three
    degrees of freedom; skin = 2 c_N sqrt(2 D steps dt), at least `minimum`.
    """
    from scipy.stats import chi

    c = float(chi.isf(1.0 / max(int(n), 2), 3))
    return max(float(minimum), 2.0 * c * math.sqrt(2.0 * diffusion * steps * dt))


def _params(model: DLVO, r_cut: float, bond_gap: float, bonding: bool):
    bk = _kernels()
    p = bk.DLVOParams()
    d = model.diameter
    rc = d + model.min_gap
    p.hamaker = float(model.hamaker)
    p.d0 = float(d)
    p.el = float(model.el_prefactor)
    p.kappa = float(model.kappa)
    p.r_cap = float(rc)
    p.f_cap = float(model.vdw_force(rc)) if model.hamaker > 0 else 0.0
    p.r_cut = float(r_cut)
    p.bond_gap = float(bond_gap)
    p.bonding = 1 if bonding else 0
    return p


class DLVOForce:
    """Engine force term: DLVO pair force of unbonded candidate pairs + irreversible bonding.

    model: DLVO; r_cut: centre-distance cutoff [m] (default model.cutoff(), >= 1.5 d0);
    bond_gap: surface gap below which a pair bonds (default model.min_gap); bonding: on/off.
    The simulation's reach must cover the cutoff (reach >= r_cut - d0). Parameters live in a
    device array, so ``set`` changes them without invalidating captured CUDA graphs.
    """

    def __init__(
        self,
        sim,
        model: DLVO,
        *,
        r_cut: float | None = None,
        bond_gap: float | None = None,
        bonding: bool = True,
    ):
        r = sim.radii
        d = model.diameter
        if not np.allclose(r, 0.5 * d, rtol=1e-9, atol=0):
            raise InputError(
                f"the DLVO force is for equal spheres: all radii must be diameter/2 = {0.5 * d:.6g} m "
                f"(got {r.min():.6g} .. {r.max():.6g} m)"
            )
        self.sim = sim
        self.r_cut = float(model.cutoff() if r_cut is None else r_cut)
        if self.r_cut <= d:
            raise InputError(f"DLVO cutoff {self.r_cut:.4g} m must exceed the diameter {d:.4g} m")
        if sim.reach < self.r_cut - d - 1e-12 * d:
            raise InputError(
                f"simulation reach {sim.reach:.4g} m does not cover the DLVO cutoff (needs reach >= "
                f"r_cut - d0 = {self.r_cut - d:.4g} m)"
            )
        self.bond_gap = float(model.min_gap if bond_gap is None else bond_gap)
        if not (0 <= self.bond_gap < 0.1 * d):
            raise InputError(f"bond_gap must be in [0, 0.1 d0), got {self.bond_gap}")
        self.model = model
        self.bonding = bool(bonding)
        self.params = wp.array(
            [_params(model, self.r_cut, self.bond_gap, self.bonding)],
            dtype=_kernels().DLVOParams,
            device=sim.device,
        )

    def set(self, model: DLVO | None = None, *, bonding: bool | None = None) -> None:
        """Change the potential (same diameter) and/or the bonding switch between steps."""
        if model is not None:
            if abs(model.diameter - self.model.diameter) > 1e-12 * self.model.diameter:
                raise InputError("the particle diameter cannot change during a run")
            self.model = model
        if bonding is not None:
            self.bonding = bool(bonding)
        self.params.assign([_params(self.model, self.r_cut, self.bond_gap, self.bonding)])

    def launch_key(self) -> tuple:
        """No launch scalars: every parameter lives in the device array ``params``."""
        return ()

    def apply(self, sim) -> None:
        bk = _kernels()
        wp.launch(
            bk.dlvo_forces,
            sim.n,
            inputs=[
                sim.x,
                sim.radius,
                sim.cand,
                sim.count,
                sim.partner,
                sim.fs,
                sim.bond,
                sim.L,
                sim.periodic,
                self.params,
            ],
            outputs=[sim.f, sim.status],
            device=sim.device,
        )

    def forces_at(self, r) -> np.ndarray:
        """The device pair force (dlvo_force) at centre distances r [m] (tests, reports)."""
        bk = _kernels()
        r = np.ascontiguousarray(np.asarray(r, dtype=np.float64).ravel())
        ra = wp.array(r, dtype=wp.float64, device=self.sim.device)
        out = wp.zeros(len(r), dtype=wp.float64, device=self.sim.device)
        wp.launch(bk.eval_dlvo_force, len(r), inputs=[ra, self.params, out], device=self.sim.device)
        return out.numpy()


def device_pair_force(model: DLVO, r, device: str = "cpu") -> np.ndarray:
    """dlvo_force of kernels/brownian.py evaluated on `device` at centre distances r [m]."""
    from . import device as _device

    bk = _kernels()
    dev = _device.resolve(device)
    r = np.ascontiguousarray(np.asarray(r, dtype=np.float64).ravel())
    params = wp.array([_params(model, model.cutoff(), model.min_gap, False)], dtype=bk.DLVOParams, device=dev)
    out = wp.zeros(len(r), dtype=wp.float64, device=dev)
    wp.launch(
        bk.eval_dlvo_force,
        len(r),
        inputs=[wp.array(r, dtype=wp.float64, device=dev), params, out],
        device=dev,
    )
    return out.numpy()


class BondBending:
    """Engine force term: bending and twisting stiffness of bonds (rigid aggregates).

    Each bond resists the relative rotation theta of its two particles with a couple
    M = -k_r theta [N m] (k_r in N m / rad; default ``bending_stiffness(sim.dt, a)``). Together
    with a tangential bond stiffness (sliding) and integrated spins, a bonded cluster then keeps
    its shape and moves as a body (it still translates and rotates freely: a rigid rotation
    has w_a = w_b and no couple). Without it bonds are hinges: bonded particles roll around
    each other. The history (theta, owner) follows the engine's contact slots.
    """

    def __init__(self, sim, k_r: float | None = None):
        a = float(np.max(sim.radii))
        k = bending_stiffness(sim.dt, a) if k_r is None else float(k_r)
        if not (k > 0 and math.isfinite(k)):
            raise InputError(f"bond bending stiffness must be finite and > 0 N m/rad, got {k}")
        self.k_r = k
        shape = sim.partner.shape
        self.theta = wp.zeros(shape, dtype=wp.vec3d, device=sim.device)
        self.owner = wp.full(shape, -1, dtype=wp.int32, device=sim.device)

    def launch_key(self) -> tuple:
        return (self.k_r,)

    def apply(self, sim) -> None:
        if sim.partner.shape != self.theta.shape:
            raise InputError("the contact table changed size: create BondBending after resizing it")
        wp.launch(
            _kernels().bond_bending,
            sim.n,
            inputs=[sim.w, sim.partner, sim.bond, self.owner, self.theta, self.k_r, float(sim.dt)],
            outputs=[sim.t],
            device=sim.device,
        )

    def state(self) -> dict:
        """History arrays (checkpoints)."""
        return {"theta": self.theta.numpy(), "owner": self.owner.numpy()}

    def load_state(self, state: dict) -> None:
        self.theta.assign(np.asarray(state["theta"], dtype=np.float64))
        self.owner.assign(np.asarray(state["owner"], dtype=np.int32))


class BrownianIntegrator:
    """Overdamped Langevin integrator (engine hook ``sim.integrator = BrownianIntegrator(sim)``).

    temperature [K], viscosity eta [Pa s]; seed (default sim.seed); rotation: integrate spins
    too (default: when any shear stiffness is set, so tangential bonds see rotational noise);
    noise: scale of the Brownian term (1 physical; 0 = deterministic). The random numbers are
    f(seed, step, particle) (counter-based); the step counter lives on the device.
    """

    def __init__(
        self,
        sim,
        *,
        temperature: float = 293.0,
        viscosity: float = ETA_WATER,
        seed: int | None = None,
        rotation: bool | None = None,
        noise: float = 1.0,
    ):
        if not (temperature > 0 and math.isfinite(temperature)):
            raise InputError(f"temperature must be finite and > 0 K, got {temperature}")
        if not (viscosity > 0 and math.isfinite(viscosity)):
            raise InputError(f"viscosity must be finite and > 0 Pa s, got {viscosity}")
        if not (noise >= 0 and math.isfinite(noise)):
            raise InputError(f"noise scale must be finite and >= 0, got {noise}")
        self.temperature = float(temperature)
        self.viscosity = float(viscosity)
        self.seed = int(sim.seed if seed is None else seed) % (2**31 - 1)  # a Warp int32 seed
        self.rotation = bool(np.any(sim.ks.numpy() > 0)) if rotation is None else bool(rotation)
        self.noise = float(noise)
        self.counter = wp.zeros(sim.n, dtype=wp.int32, device=sim.device)

    @property
    def kT(self) -> float:
        return KB * self.temperature

    @property
    def steps(self) -> int:
        """Brownian steps taken (the noise counter)."""
        return int(self.counter.numpy()[0]) if self.counter.shape[0] else 0

    @steps.setter
    def steps(self, value: int) -> None:
        self.counter.fill_(int(value))

    def diffusion(self, radius: float) -> float:
        return diffusion_coefficient(radius, self.temperature, self.viscosity)

    def launch_key(self) -> tuple:
        """Scalars passed to the kernel launch (baked into captured CUDA graphs).

        The engine recaptures its graphs when this changes, so the attributes may be changed
        between ``sim.run`` calls (dt and skin are in the engine's own key).
        """
        return (self.seed, float(self.kT), self.viscosity, self.rotation, self.noise)

    def apply(self, sim) -> None:
        bk = _kernels()
        wp.launch(
            bk.bd_integrate,
            sim.n,
            inputs=[
                sim.x,
                sim.v,
                sim.w,
                sim.f,
                sim.t,
                sim.f_ext,
                sim.radius,
                sim.motion,
                sim.x_ref,
                sim.r_ref,
                self.counter,
                self.seed,
                float(self.kT),
                float(self.viscosity),
                float(sim.dt),
                1 if self.rotation else 0,
                float(self.noise),
                0.5 * sim.skin,
                sim.L,
                sim.periodic,
                sim.rebuild_flag,
                sim.status,
            ],
            device=sim.device,
        )

    def to_dict(self) -> dict:
        return {
            "temperature": self.temperature,
            "viscosity": self.viscosity,
            "seed": self.seed,
            "rotation": self.rotation,
            "noise": self.noise,
        }


def coordination_numbers(sim, tolerance: float = 0.01) -> np.ndarray:
    """Per-particle contact numbers: neighbours closer than (1 + tolerance)(r_i + r_j).

    Counted on the device from the neighbour candidates (thesis d_eps = (1 + eps) d0); needs
    2 (1 + tolerance) r_max <= 2 r_max + reach (true for any DLVO cutoff >= 1.5 d0), else
    falls back to the engine's host (k-d tree) count.
    """
    bk = _kernels()
    rmax = float(np.max(sim.radii))
    if 2.0 * tolerance * rmax > sim.reach:
        return sim.coordination_numbers(tolerance)
    sim.update_neighbors()  # candidates pending (e.g. before the first step)
    out = wp.zeros(sim.n, dtype=wp.int32, device=sim.device)
    wp.launch(
        bk.contact_counts,
        sim.n,
        inputs=[sim.x, sim.radius, sim.cand, sim.count, sim.L, sim.periodic, 1.0 + float(tolerance), out],
        device=sim.device,
    )
    return out.numpy()


def bond_gaps(sim) -> np.ndarray:
    """Surface gaps [m] of all bonds (each once; negative = interpenetration)."""
    bk = _kernels()
    g = wp.zeros((sim.n, sim.n_slots), dtype=wp.float64, device=sim.device)
    wp.launch(
        bk.pair_gaps,
        sim.n,
        inputs=[sim.x, sim.radius, sim.partner, sim.bond, sim.L, sim.periodic, g],
        device=sim.device,
    )
    part = sim.partner.numpy()
    gaps = g.numpy()
    i, s = np.nonzero((sim.bond.numpy() != 0) & (part >= 0))
    keep = i < part[i, s]
    return gaps[i[keep], s[keep]]
