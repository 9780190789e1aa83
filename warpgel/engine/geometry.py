"""Geometry changes between runs (the Geometry mixin of Simulation): prescribed motion,
radii from the host (`set_radii`), and radius growth on the device (`grow_radii`: void
growth, thesis VEM Step 3), where one kernel sets the radius of every particle of one kind
and updates its mass and inertia in place:

    sim.grow_radii(kind=1, radius=r, density=rho_V, mass_floor=m_min)

sets r [m] for the particles of `kind`, m = max(rho 4/3 pi r^3 density_scaling, mass_floor)
[kg] and I = 2/5 m r^2 (kernels/integrate.grow_kind), and flags a neighbour rebuild, with no
device -> host copy: the cell list is checked against the radius given (host-known), and the
time step against the new masses of that kind (host copies of the stiffnesses, read once).
The arithmetic is that of the host path a protocol would take with `set_radii(r, masses=m)`
for m = np.maximum(rho * 4.0 / 3.0 * math.pi * r**3, floor) (what VoidExpansion.masses does),
so the results are the same to the bit (tests/engine/test_growth.py). VoidExpansion's
growth cycle can call it instead of set_radii (no device -> host copy per cycle).
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from ..errors import InputError


def grow_radii(sim, kind: int, radius: float, density: float, mass_floor: float = 0.0) -> None:
    """Device growth (module docstring)."""
    from ..kernels import integrate as ki

    r, rho, floor = float(radius), float(density), float(mass_floor)
    if not (r > 0 and math.isfinite(r)) or not (rho > 0 and math.isfinite(rho)):
        raise InputError(f"grow_radii needs a finite radius and density > 0, got {radius}, {density}")
    if not (floor >= 0 and math.isfinite(floor)):
        raise InputError(f"mass_floor must be finite and >= 0 kg, got {mass_floor}")
    sel = sim.state.kind_host == int(kind)
    if not np.any(sel):
        return
    c = rho * 4.0 / 3.0 * math.pi
    m = max(c * r**3 * sim.state.density_scaling, floor)
    _check_dt(sim, sel, m)
    n = sim.neighbors
    n.ensure_grid(None, sim.state.x, rmax=max(r, n.rmax_seen))
    wp.launch(
        ki.grow_kind,
        sim.n,
        inputs=[sim.ctx.particles, int(kind), r, c, float(sim.state.density_scaling), floor, n.flag],
        device=sim.device,
    )
    n.host_request = True  # the next run rebuilds on the host first (pair table sized there)


def _check_dt(sim, sel: np.ndarray, m: float) -> None:
    if sim.dt is None:
        return
    st = sim.state
    if getattr(st, "_stiff_host", None) is None:
        st._stiff_host = np.maximum(st.per_particle("kn"), 2.5 * st.per_particle("ks"))
    free = sel & (st.motion.numpy() == 0)
    if np.any(free):
        crit = float(np.sqrt(m / st._stiff_host[free].max()))
        if sim.dt > crit * (1 + 1e-12):
            raise InputError(
                f"after the radius change the time step {sim.dt:.4g} s exceeds the critical step {crit:.4g} s"
            )


class Geometry:
    """Host changes of the geometry and motion of a Simulation (needs state, neighbors,
    velocities / spins, critical_dt, request_rebuild, _invalidate)."""

    def set_prescribed(self, mask, velocity=None, spin=None) -> None:
        """Mark particles whose velocity/spin are prescribed (not integrated from forces), e.g.
        wall layers; velocity [m/s] and spin [rad/s] set for the masked ones (default zero)."""
        mask = np.asarray(mask, dtype=bool).reshape(self.n)
        self.state.set_prescribed(self.state.stored(mask))
        if velocity is not None or spin is not None:
            v = self.velocities
            w = self.spins
            v[mask] = 0.0 if velocity is None else velocity
            w[mask] = 0.0 if spin is None else spin
            self.velocities = v
            self.spins = w
        self._invalidate()

    def set_radii(self, radii, *, update_mass: bool = True, masses=None) -> None:
        """Change radii [m] between steps (void growth) keeping the contact history.

        Masses follow from density (times density_scaling) unless given explicitly [kg]. The
        time step is re-checked against the new critical step.
        """
        r = np.asarray(radii, dtype=np.float64)
        if r.shape == (self.n,) and np.all(r > 0):
            r = self.state.stored(r)  # else set_radii reports the bad input (in id order)
        self.state.set_radii(r)
        if masses is not None:
            self.set_masses(masses)
        elif update_mass:
            self.state.masses_from_density()
        self.neighbors.ensure_grid(self.state.radius, self.state.x)
        crit = self.critical_dt()
        if self._dt is not None and self._dt > crit * (1 + 1e-12):
            raise InputError(
                f"after the radius change the time step {self._dt:.4g} s exceeds the critical step "
                f"{crit:.4g} s"
            )
        self.request_rebuild()

    def grow_radii(self, kind: int, radius: float, density: float, mass_floor: float = 0.0) -> None:
        """Set the radius [m] of every particle of `kind` on the device, its mass to
        max(density 4/3 pi r^3 density_scaling, mass_floor) [kg] and inertia 2/5 m r^2, keeping
        the contact history (module docstring; void growth without a host round trip)."""
        grow_radii(self, kind, radius, density, mass_floor)
