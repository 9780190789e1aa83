"""Brownian dynamics on the DEM engine: the overdamped Langevin integrator (an Integrator) and
the Stokes drag relations it rests on.

``sim.integrator = BrownianIntegrator(sim)`` replaces the damped leapfrog by

    dx = F / (6 pi eta a) dt + sqrt(2 D dt) xi,   D = kB T / (6 pi eta a)

(free-draining: every particle, bonded or not, has its own Stokes drag and noise). Bonds are
the engine's contact bonds: a linear normal spring of pair stiffness K at rest length d0
(tension and compression), no tangential stiffness by default (central bonds: bonded
particles may roll and slide around each other, as under the central DLVO potential).
Explicit Euler of a bond is stable for K dt / gamma < 1 / z_max; ``bond_stiffness(dt)`` uses
K = gamma / (16 dt). The DLVO force and bond bending are force terms (warpgel.engine.forces);
the time-step choice of a BD run is protocol work (warpgel.protocols.coagulation.setup).
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from ..dlvo import KB
from ..errors import InputError
from .integrators import launch

ETA_WATER = 1e-3  # Pa s
BOND_FACTOR = 1.0 / 16.0  # K dt / gamma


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


class BrownianIntegrator:
    """Integrator: overdamped Langevin step (module docstring; kernels/brownian.bd_integrate).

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
        self.rotation = bool(np.any(sim.state.per_particle("ks") > 0)) if rotation is None else bool(rotation)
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

    def reorder(self, order, flipped, sim) -> None:
        """Follow a spatial re-sort: the step counters move with their particles."""
        self.counter.assign(self.counter.numpy()[order])

    def diffusion(self, radius: float) -> float:
        return diffusion_coefficient(radius, self.temperature, self.viscosity)

    def launch_key(self) -> tuple:
        """Scalars passed to the kernel launch (baked into captured CUDA graphs).

        The engine recaptures its graphs when this changes, so the attributes may be changed
        between ``sim.run`` calls (dt and skin are in the engine's own key).
        """
        return (self.seed, float(self.kT), self.viscosity, self.rotation, self.noise)

    def _own(self, ctx) -> list:
        """The kernel arguments of this integrator (after P, N): the noise counter and the
        step's scalars (kernels/brownian.py Langevin)."""
        from ..kernels import brownian as kb

        s = kb.Langevin()
        s.seed = self.seed
        s.kT = float(self.kT)
        s.eta = float(self.viscosity)
        s.dt = float(ctx.dt)
        s.rotation = 1 if self.rotation else 0
        s.noise = float(self.noise)
        return [self.counter, s]

    def apply(self, ctx) -> None:
        from ..kernels import brownian as kb

        launch(kb.bd_integrate, ctx, *self._own(ctx))

    def fuses_with(self, term) -> bool:
        """Whether `term`, the last force term of a step, can gather inside this integrator's
        kernel (apply_with): the DLVO force."""
        from .forces.dlvo import DLVOForce

        return isinstance(term, DLVOForce)

    def apply_with(self, ctx, term) -> None:
        """term.apply + apply in two launches instead of three: the DLVO pair pass, then
        dlvo_gather_bd (the gather and the step in one thread per particle: the same
        operations, so the same bits as the separate kernels)."""
        from ..kernels import brownian as kb

        f_pair = term.apply_pairs(ctx)
        P, N, C = ctx.particles, ctx.candidates, ctx.contacts
        wp.launch(
            kb.dlvo_gather_bd,
            ctx.n,
            inputs=[P, N, C, f_pair, *self._own(ctx), float(ctx.half_skin), ctx.L, ctx.periodic, ctx.rebuild],
            outputs=[ctx.status],
            device=ctx.device,
            block_dim=ctx.block,
        )

    def to_dict(self) -> dict:
        return {
            "temperature": self.temperature,
            "viscosity": self.viscosity,
            "seed": self.seed,
            "rotation": self.rotation,
            "noise": self.noise,
        }
