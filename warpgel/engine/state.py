"""ParticleState: the per-particle device arrays of a Simulation (length N, SI units).

Storage order and labels: the arrays hold the particles in a storage order that a spatial
re-sort (warpgel/engine/resort.py) may change during a run; the particle ids of the public
API are labels: label[k] is the id of the particle stored at k, rank[id] where it is stored.
`public(a)` turns a storage-order host array into id order, `stored(a)` the reverse (both
the identity until the first re-sort; until then the device label and rank are one zero
each, read as the identity by kernels.tables.label_of / rank_of). StateAccess returns and
takes id order.
"""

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


def by_kind(values: np.ndarray, kind: np.ndarray) -> np.ndarray:
    """Per-particle `values` (N,) as a table indexed by kind when they depend on the kind
    alone (bit for bit) and there are fewer kinds than particles, else `values` itself; the
    kernels read either form (kernels.tables.kn_of): 16 B per particle saved for kn and ks."""
    v = np.ascontiguousarray(values, dtype=np.float64)
    k = np.asarray(kind, dtype=np.int64)
    if k.size == 0 or k.min() < 0 or k.max() + 1 >= len(v):
        return v
    table = np.zeros(int(k.max()) + 1)
    table[k] = v
    return table if np.array_equal(table[k].view(np.int64), v.view(np.int64)) else v


class ParticleState:
    """Positions x [m], velocities v [m/s], spins w [rad/s], forces f [N] and torques t [N m]
    of the last step, external forces f_ext [N] (one zero until set: 24 B per particle saved
    where no protocol applies any), radius [m], particle stiffnesses kn, ks [N/m] ((N,), or
    a table by kind: by_kind; host copies through `stiffness`), kind, motion (1 = prescribed
    velocity), inverse mass [1/kg] and inertia [1/(kg m^2)], label / rank (module
    docstring). Masses follow from the density rho [kg/m^3] times density_scaling (inertia
    2/5 m r^2) unless set explicitly. N never changes; arrays are replaced only when f_ext
    is first set and when a checkpoint loads kn, ks. Host-side arrays (rho, kind_host) are
    in storage order.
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
        "label",
        "rank",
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
        self.f_ext = wp.zeros(1, dtype=wp.vec3d, device=d)  # (N,) once set: external_forces()
        self.radius = wp.array(structure.radii, dtype=wp.float64, device=d)
        self.kn = wp.array(by_kind(kn, structure.kind), dtype=wp.float64, device=d)  # (N,) or by kind
        self.ks = wp.array(by_kind(ks, structure.kind), dtype=wp.float64, device=d)
        self.kind = wp.array(structure.kind, dtype=wp.int8, device=d)
        self.motion = wp.zeros(n, dtype=wp.int8, device=d)
        self.on_change = lambda: None  # an array was replaced (set_per_particle)
        self.inv_mass = self.inv_inertia = None  # (N,) or by kind: masses_from_density
        self.label = wp.zeros(1, dtype=wp.int32, device=d)  # (N,) after a first re-sort: set_labels
        self.rank = wp.zeros(1, dtype=wp.int32, device=d)
        self.perm: np.ndarray | None = None  # id stored at each index (None: identity)
        self.rank_host: np.ndarray | None = None  # storage index of each id (None: identity)
        self.masses_from_density()

    def external_forces(self) -> np.ndarray:
        """f_ext [N] on the host, (N, 3) in storage order (zeros while none was set: the device
        array is then a single zero, which kernels.integrate.external_force reads as 0)."""
        if self.f_ext.shape[0] != self.n:
            return np.zeros((self.n, 3))
        return self.f_ext.numpy().astype(np.float64)

    def set_external_forces(self, f: np.ndarray) -> bool:
        """f_ext <- f (N, 3) [N], storage order; True if the array was replaced (the first time
        forces are set: kernel structs and graphs must then be rebuilt)."""
        if self.f_ext.shape[0] == self.n:
            self.f_ext.assign(f)
            return False
        self.f_ext = wp.array(f, dtype=wp.vec3d, device=self.device)
        return True

    def per_particle(self, name: str) -> np.ndarray:
        """kn, ks, inv_mass or inv_inertia on the host, (N,) in storage order (expanded from
        the table by kind where the device holds one: by_kind)."""
        a = getattr(self, name).numpy().astype(np.float64)
        return a if a.shape[0] == self.n else a[self.kind_host]

    def set_per_particle(self, name: str, values: np.ndarray) -> None:
        """kn, ks, inv_mass or inv_inertia <- values (N,), storage order: stored by kind where
        they allow it (by_kind); in place if the form is unchanged, else the array is replaced
        and `on_change()` called (kernel structs and graphs must be rebuilt)."""
        v = by_kind(values, self.kind_host)
        a = getattr(self, name, None)
        if a is not None and a.shape[0] == len(v):
            a.assign(v)
            return
        setattr(self, name, wp.array(v, dtype=wp.float64, device=self.device))
        self.on_change()

    def spare_positions(self) -> wp.array:
        """The second position buffer of the fused steps (allocated on first use)."""
        if getattr(self, "x_spare", None) is None:
            self.x_spare = wp.empty_like(self.x)
        return self.x_spare

    def swap_positions(self) -> None:
        """x <-> the spare buffer (after a fused step wrote the new positions there)."""
        self.x, self.x_spare = self.x_spare, self.x

    def set_labels(self, label: np.ndarray | None) -> None:
        """Device label / rank maps for the ids stored at each index (`label`, None: the
        identity, stored as one zero each that kernels.tables.label_of reads as i)."""
        d = self.device
        if label is None:
            self.label = wp.zeros(1, dtype=wp.int32, device=d)
            self.rank = wp.zeros(1, dtype=wp.int32, device=d)
            return
        rank = np.empty_like(label)
        rank[label] = np.arange(self.n)
        self.label = wp.array(label.astype(np.int32), dtype=wp.int32, device=d)
        self.rank = wp.array(rank.astype(np.int32), dtype=wp.int32, device=d)

    def public(self, a: np.ndarray) -> np.ndarray:
        """A storage-order host array (first axis N) in id order."""
        return a if self.rank_host is None else a[self.rank_host]

    def stored(self, a: np.ndarray) -> np.ndarray:
        """An id-order host array (first axis N) in storage order."""
        return a if self.perm is None else np.ascontiguousarray(np.asarray(a)[self.perm])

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
        self.set_per_particle("inv_mass", 1.0 / m)
        self.set_per_particle("inv_inertia", 1.0 / (0.4 * m * r * r))

    def set_masses(self, masses) -> None:
        """Masses [kg] (inertia 2/5 m r^2 from the current radii)."""
        m = checked(masses, (self.n,), "masses")
        if np.any(m <= 0):
            raise InputError("masses must be positive")
        r = self.radius.numpy().astype(np.float64)
        self.set_per_particle("inv_mass", 1.0 / m)
        self.set_per_particle("inv_inertia", 1.0 / (0.4 * m * r * r))

    def masses(self) -> np.ndarray:
        """Masses [kg] (inf where the inverse mass is 0)."""
        im = self.per_particle("inv_mass")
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
        im = self.per_particle("inv_mass")
        free = (self.motion.numpy() == 0) & (im > 0)
        if not np.any(free):
            return float("inf")
        k = np.maximum(self.per_particle("kn"), 2.5 * self.per_particle("ks"))[free]
        return float(np.sqrt(1.0 / (im[free] * k)).min())


class StateAccess:
    """Host access to a Simulation's particle state (copies; setters validate). Needs
    `state` (ParticleState), `n`, `box`, `neighbors`, `request_rebuild()` and `_invalidate()`."""

    def _get(self, name: str) -> np.ndarray:
        """The device array `name` of the state as float64, in id order."""
        return self.state.public(getattr(self.state, name).numpy().astype(np.float64))

    @property
    def positions(self) -> np.ndarray:
        return self._get("x")

    @positions.setter
    def positions(self, value) -> None:
        x = self.box.wrap(checked(value, (self.n, 3), "positions"))
        if not np.all(self.box.inside(x)):
            bad = int(np.flatnonzero(~self.box.inside(x))[0])
            raise InputError(f"particle {bad} lies outside the non-periodic box")
        self.state.x.assign(self.state.stored(x))
        self.request_rebuild()

    @property
    def velocities(self) -> np.ndarray:
        return self._get("v")

    @velocities.setter
    def velocities(self, value) -> None:
        self.state.v.assign(self.state.stored(checked(value, (self.n, 3), "velocities")))

    @property
    def spins(self) -> np.ndarray:
        return self._get("w")

    @spins.setter
    def spins(self, value) -> None:
        self.state.w.assign(self.state.stored(checked(value, (self.n, 3), "spins")))

    @property
    def forces(self) -> np.ndarray:
        """Forces of the last step (contacts + force terms, without damping) [N]."""
        return self._get("f")

    @property
    def torques(self) -> np.ndarray:
        return self._get("t")

    @property
    def radii(self) -> np.ndarray:
        return self._get("radius")

    @property
    def masses(self) -> np.ndarray:
        return self.state.public(self.state.masses())

    @property
    def kinds(self) -> np.ndarray:
        return self.state.public(self.state.kind_host).copy()

    def set_external_force(self, value) -> None:
        """Constant external force per particle [N] ((3,) or (N, 3)), added every step."""
        if self.state.set_external_forces(self.state.stored(checked(value, (self.n, 3), "external forces"))):
            self._invalidate()

    def set_masses(self, masses) -> None:
        """Set masses [kg] (inertia 2/5 m r^2), e.g. a floor on the inertia of void particles."""
        self.state.set_masses(self.state.stored(checked(masses, (self.n,), "masses")))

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
        """Velocity [m/s] (3,) of the particles `ids` (host particle ids, or a device int32 array
        of storage indices),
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
            if self.state.rank_host is not None:  # ids -> storage indices (a re-sorted run)
                idx = self.state.rank_host[idx]
            ids = wp.array(idx.astype(np.int32), dtype=wp.int32, device=self.device)
        if ids.shape[0]:
            wp.launch(
                kp.set_velocity, ids.shape[0], inputs=[ids, wp.vec3d(*vel), self.state.v], device=self.device
            )

    def zero_velocities(self) -> None:
        """v = w = 0 for every integrated particle (device work)."""
        from ..kernels import integrate as ki

        wp.launch(ki.zero_velocities, self.n, inputs=[self.ctx.particles], device=self.device)
