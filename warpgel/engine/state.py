"""ParticleState: the per-particle device arrays of a Simulation (length N, SI units)."""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from ..errors import InputError


def checked(value, shape, name) -> np.ndarray:
    """`value` as a finite float64 array of `shape` (broadcast), else InputError."""
    a = np.asarray(value, dtype=np.float64)
    if a.shape != shape:
        a = np.broadcast_to(a, shape)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} contain NaN or infinite values")
    return np.ascontiguousarray(a)


class ParticleState:
    """Positions x [m], velocities v [m/s], spins w [rad/s], forces f [N] and torques t [N m]
    of the last step, external forces f_ext [N], radius [m], particle stiffnesses kn, ks
    [N/m], kind, motion (1 = prescribed velocity), inverse mass [1/kg] and inertia
    [1/(kg m^2)]. Masses follow from the density rho [kg/m^3] times density_scaling
    (inertia 2/5 m r^2) unless set explicitly. N never changes, so no array is ever replaced.
    """

    ARRAYS = (
        "x",
        "v",
        "w",
        "f",
        "t",
        "f_ext",
        "radius",
        "kn",
        "ks",
        "kind",
        "motion",
        "inv_mass",
        "inv_inertia",
    )

    def __init__(self, structure, kn, ks, rho, density_scaling: float, device: str):
        n = structure.n
        d = device
        self.n = n
        self.device = device
        self.rho = np.asarray(rho, dtype=np.float64)
        self.density_scaling = float(density_scaling)
        self.kind_host = structure.kind.copy()
        self.x = wp.array(structure.positions, dtype=wp.vec3d, device=d)
        self.v = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.w = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.f = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.t = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.f_ext = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.radius = wp.array(structure.radii, dtype=wp.float64, device=d)
        self.kn = wp.array(kn, dtype=wp.float64, device=d)
        self.ks = wp.array(ks, dtype=wp.float64, device=d)
        self.kind = wp.array(structure.kind, dtype=wp.int8, device=d)
        self.motion = wp.zeros(n, dtype=wp.int8, device=d)
        self.inv_mass = wp.zeros(n, dtype=wp.float64, device=d)
        self.inv_inertia = wp.zeros(n, dtype=wp.float64, device=d)
        self.masses_from_density()

    def struct(self):
        """The kernels' Particles struct (references to these arrays)."""
        from ..kernels.tables import Particles

        p = Particles()
        for name in self.ARRAYS:
            setattr(p, name, getattr(self, name))
        return p

    # ------------------------------------------------------------------ masses
    def masses_from_density(self) -> None:
        """m = rho 4/3 pi r^3 density_scaling, inertia 2/5 m r^2 from the current radii."""
        r = self.radius.numpy().astype(np.float64)
        m = self.rho * (4.0 / 3.0) * np.pi * r**3 * self.density_scaling
        self.inv_mass.assign(1.0 / m)
        self.inv_inertia.assign(1.0 / (0.4 * m * r * r))

    def set_masses(self, masses) -> None:
        """Masses [kg] (inertia 2/5 m r^2 from the current radii)."""
        m = checked(masses, (self.n,), "masses")
        if np.any(m <= 0):
            raise InputError("masses must be positive")
        r = self.radius.numpy().astype(np.float64)
        self.inv_mass.assign(1.0 / m)
        self.inv_inertia.assign(1.0 / (0.4 * m * r * r))

    def masses(self) -> np.ndarray:
        """Masses [kg] (inf where the inverse mass is 0)."""
        im = self.inv_mass.numpy()
        with np.errstate(divide="ignore"):
            return np.where(im > 0, 1.0 / im, np.inf)

    # ------------------------------------------------------------------ geometry
    def set_radii(self, radii) -> np.ndarray:
        """Radii [m] (validated, > 0); returns them as float64."""
        r = checked(radii, (self.n,), "radii")
        if np.any(r <= 0):
            raise InputError(f"radii must be positive (particle {int(np.argmin(r))} has {r.min()})")
        self.radius.assign(r)
        return r

    def set_prescribed(self, mask) -> None:
        """motion = 1 for the masked particles, 0 for the others."""
        m = np.zeros(self.n, dtype=np.int8)
        m[np.asarray(mask, dtype=bool).reshape(self.n)] = 1
        self.motion.assign(m)

    def critical_dt(self) -> float:
        """min over free particles of sqrt(m / max(kn, 2.5 ks)) [s] (inf if none is free)."""
        im = self.inv_mass.numpy()
        free = (self.motion.numpy() == 0) & (im > 0)
        if not np.any(free):
            return float("inf")
        k = np.maximum(self.kn.numpy(), 2.5 * self.ks.numpy())[free]
        return float(np.sqrt(1.0 / (im[free] * k)).min())


class StateAccess:
    """Host access to a Simulation's particle state (copies; setters validate). Needs
    `state` (ParticleState), `n`, `box`, `neighbors` and `request_rebuild()`."""

    @property
    def positions(self) -> np.ndarray:
        return self.state.x.numpy().astype(np.float64)

    @positions.setter
    def positions(self, value) -> None:
        x = self.box.wrap(checked(value, (self.n, 3), "positions"))
        if not np.all(self.box.inside(x)):
            bad = int(np.flatnonzero(~self.box.inside(x))[0])
            raise InputError(f"particle {bad} lies outside the non-periodic box")
        self.state.x.assign(x)
        self.neighbors.fit_cells(x, self.state.x)
        self.request_rebuild()

    @property
    def velocities(self) -> np.ndarray:
        return self.state.v.numpy().astype(np.float64)

    @velocities.setter
    def velocities(self, value) -> None:
        self.state.v.assign(checked(value, (self.n, 3), "velocities"))

    @property
    def spins(self) -> np.ndarray:
        return self.state.w.numpy().astype(np.float64)

    @spins.setter
    def spins(self, value) -> None:
        self.state.w.assign(checked(value, (self.n, 3), "spins"))

    @property
    def forces(self) -> np.ndarray:
        """Forces of the last step (contacts + force terms, without damping) [N]."""
        return self.state.f.numpy().astype(np.float64)

    @property
    def torques(self) -> np.ndarray:
        return self.state.t.numpy().astype(np.float64)

    @property
    def radii(self) -> np.ndarray:
        return self.state.radius.numpy().astype(np.float64)

    @property
    def masses(self) -> np.ndarray:
        return self.state.masses()

    @property
    def kinds(self) -> np.ndarray:
        return self.state.kind_host.copy()

    def set_external_force(self, value) -> None:
        """Constant external force per particle [N] ((3,) or (N, 3)), added every step."""
        self.state.f_ext.assign(checked(value, (self.n, 3), "external forces"))

    def set_masses(self, masses) -> None:
        """Set masses [kg] (inertia 2/5 m r^2), e.g. a floor on the inertia of void particles."""
        self.state.set_masses(masses)

    def set_density_scaling(self, scaling: float) -> None:
        """Scale every mass and inertia to `scaling` times its unscaled value (time-step scaling
        of quasi-static protocols; reported as info()["density_scaling"]).

        With masses c m (c = scaling / the old scaling) the same forces replay the trajectory
        sqrt(c) times slower, so velocities and spins are divided by sqrt(c): the state maps
        onto the scaled system at the same positions. The time step is kept (the critical step
        grows by sqrt(c)); set a new one with `dt`."""
        if not (isinstance(scaling, int | float) and math.isfinite(scaling) and scaling > 0):
            raise InputError(f"density scaling must be finite and > 0, got {scaling!r}")
        c = float(scaling) / self.state.density_scaling
        if c == 1.0:
            return
        self.state.inv_mass.assign(self.state.inv_mass.numpy() / c)  # infinite masses stay
        self.state.inv_inertia.assign(self.state.inv_inertia.numpy() / c)
        self.state.density_scaling = float(scaling)
        self.velocities = self.velocities / math.sqrt(c)
        self.spins = self.spins / math.sqrt(c)

    def set_group_velocity(self, ids, velocity) -> None:
        """Velocity [m/s] (3,) of the particles `ids` (host indices or a device int32 array),
        written on the device; every other velocity, the step context and captured CUDA
        graphs stay as they are (prescribed walls between runs: mark them with
        `set_prescribed` first, which does clear the graphs)."""
        from ..kernels import plates as kp

        vel = checked(velocity, (3,), "group velocity")
        if not isinstance(ids, wp.array):
            idx = np.asarray(ids, dtype=np.int64).reshape(-1)
            if idx.size and (idx.min() < 0 or idx.max() >= self.n):
                raise InputError(
                    f"group velocity: particle ids must be in [0, {self.n}), got {idx.min()}..{idx.max()}"
                )
            ids = wp.array(idx.astype(np.int32), dtype=wp.int32, device=self.device)
        if ids.shape[0]:
            wp.launch(
                kp.set_velocity, ids.shape[0], inputs=[ids, wp.vec3d(*vel), self.state.v], device=self.device
            )

    def zero_velocities(self) -> None:
        """v = w = 0 for every integrated particle (device work)."""
        from ..kernels import integrate as ki

        wp.launch(ki.zero_velocities, self.n, inputs=[self.ctx.particles], device=self.device)
