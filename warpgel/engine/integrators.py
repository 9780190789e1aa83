"""The DEM integrators (Integrator seam): damped leapfrog (the default), quick-min, descent.

- DampedLeapfrog: central difference with Cundall local damping alpha (thesis eq. 3.5, 3.6;
  kernels/integrate.py). Local damping is proportional to |F|, so a particle in free flight
  is not damped at all.
- QuickMin: per-particle quick-min energy minimisation (kernels/relax.py): before each
  leapfrog step a particle keeps only the part of its velocity along its net force, none if
  it points uphill. It rolls downhill with momentum but stops at once in free flight, and
  ends in a local energy minimum in far fewer steps than descent near jamming. No local
  damping (the projection is the dissipation).
- Descent: the damped leapfrog, then velocities and spins set to zero (thesis sec. 8.2.2).
  With v = 0 before every step the damping term vanishes and a step is x += F dt^2 / m:
  steepest descent of the elastic energy; robust, slow near jamming.

The BrownianIntegrator (warpgel.engine.brownian) is their peer.

DampedLeapfrog and QuickMin also offer `fuse(ctx, x_out)`: the contact gather and their step
in one kernel (kernels/fused.py), which the Simulation uses when no force term runs between
the two (one kernel less per step; bit-identical).
"""

from __future__ import annotations

import warp as wp


def launch_fused(kernel, ctx, x_out, *own) -> None:
    """Launch a fused gather + integrator kernel: (P, N, C, L, periodic, status, *own,
    half_skin, rebuild, x_out), one thread per particle."""
    wp.launch(
        kernel,
        ctx.n,
        inputs=[*ctx.tables(), ctx.status, *own, float(ctx.half_skin), ctx.rebuild, x_out],
        device=ctx.device,
        block_dim=ctx.block,
    )


def launch(kernel, ctx, *own) -> None:
    """Launch an integrator kernel with its argument list (P, N, *own, half_skin, L,
    periodic, rebuild, status), one thread per particle."""
    wp.launch(
        kernel,
        ctx.n,
        inputs=[
            ctx.particles,
            ctx.candidates,
            *own,
            float(ctx.half_skin),
            ctx.L,
            ctx.periodic,
            ctx.rebuild,
            ctx.status,
        ],
        device=ctx.device,
        block_dim=ctx.block,
    )


class DampedLeapfrog:
    """Central difference with local damping alpha [-] (None: the ContactModel's damping,
    read from the step context)."""

    def __init__(self, damping: float | None = None):
        if damping is not None and not (0.0 <= float(damping) < 1.0):
            from ..errors import InputError

            raise InputError(f"damping alpha must be in [0, 1), got {damping}")
        self.damping = None if damping is None else float(damping)

    def alpha(self, ctx) -> float:
        return float(ctx.damping if self.damping is None else self.damping)

    def apply(self, ctx) -> None:
        from ..kernels import integrate as ki

        launch(ki.integrate, ctx, self.alpha(ctx), float(ctx.dt))

    def fuse(self, ctx, x_out) -> None:
        """The contact gather and this step in one kernel, positions into x_out."""
        from ..kernels import fused

        launch_fused(fused.gather_damped, ctx, x_out, self.alpha(ctx), float(ctx.dt))

    def launch_key(self) -> tuple:
        return ("damped", self.damping)


class QuickMin:
    """Per-particle quick-min energy minimiser (module docstring)."""

    def apply(self, ctx) -> None:
        from ..kernels import relax as kr

        launch(kr.quickmin_integrate, ctx, float(ctx.dt))

    def fuse(self, ctx, x_out) -> None:
        """The contact gather and this step in one kernel, positions into x_out."""
        from ..kernels import fused

        launch_fused(fused.gather_quickmin, ctx, x_out, float(ctx.dt))

    def launch_key(self) -> tuple:
        return ("quickmin",)


class Descent:
    """Steepest descent: the damped leapfrog (alpha as in DampedLeapfrog), then v = w = 0
    (module docstring)."""

    def __init__(self, damping: float | None = None):
        self.leapfrog = DampedLeapfrog(damping)

    def apply(self, ctx) -> None:
        from ..kernels import integrate as ki

        self.leapfrog.apply(ctx)
        wp.launch(ki.zero_velocities, ctx.n, inputs=[ctx.particles], device=ctx.device, block_dim=ctx.block)

    def launch_key(self) -> tuple:
        return ("descent", self.leapfrog.damping)
