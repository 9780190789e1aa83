"""DEM engine: Simulation owns device arrays; one step = neighbours, forces, integration.

Per-step order (what `Simulation.step` does, and what a captured CUDA graph replays)::

    if rebuild_flag:                       # some particle moved/grew more than skin/2
        cell list <- positions; candidate rows <- pairs with gap < skin + reach
    f, t <- contact forces (linear law, Coulomb slip, bonds), history rows updated
    f    += force terms (e.g. DLVO) registered with add_force()
    integrator: v, w <- damped central difference; x <- x + v dt (wrapped); flag rebuild

All public quantities are SI: m, kg, s, N, J, Pa.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
import warp as wp

from . import device as _device
from .box import Box
from .errors import CapacityError, DivergenceError, InputError
from .grid import CellList
from .structure import Structure

STATUS_SIZE = 9  # 1 cand overflow (max count), 2 slot overflow (i+1), 3 non-finite (i+1), 4 left box (i+1),
# 5 tensile breaks, 6 shear breaks, 7 rebuilds, 8 highest cell-list occupancy


def _kernels():
    from .kernels import contacts, integrate, neighbors, stress

    return contacts, integrate, neighbors, stress


def _hook_key(hook):
    """A hook's launch parameters (its optional ``launch_key()``): graphs are recaptured when it changes."""
    f = getattr(hook, "launch_key", None)
    return f() if callable(f) else None


def _per_particle(value, kind: np.ndarray, name: str) -> np.ndarray:
    """Scalar, {kind: value} dict or (N,) array -> (N,) float64, validated."""
    n = kind.shape[0]
    if isinstance(value, dict):
        out = np.full(n, np.nan)
        for k, val in value.items():
            out[kind == int(k)] = float(val)
        missing = np.isnan(out)
        if np.any(missing):
            raise InputError(f"{name}: no value given for particle kind {int(kind[missing][0])}")
    else:
        out = np.broadcast_to(np.asarray(value, dtype=np.float64), (n,)).astype(np.float64)
    if not np.all(np.isfinite(out)):
        raise InputError(f"{name} must be finite")
    return out


@dataclass
class ContactModel:
    """Linear contact law with contact bonds and local damping (thesis sec. 3.5, 8.2.1).

    kn, ks: normal and shear particle stiffness [N/m] (scalar, {kind: value} or (N,) array);
    contact stiffnesses combine in series, Kn = kn_a kn_b / (kn_a + kn_b).
    density: particle density [kg/m^3] (same forms). friction: mu [-]. damping: alpha [-].
    bond_normal_strength, bond_shear_strength: contact-bond strengths [N].
    """

    kn: object = 1e3
    ks: object = 1e-2
    density: object = 3690.0
    friction: float = 0.0
    damping: float = 0.7
    bond_normal_strength: float = math.inf
    bond_shear_strength: float = math.inf

    def validate(self) -> None:
        if not (0.0 <= self.damping < 1.0):
            raise InputError(f"damping alpha must be in [0, 1), got {self.damping}")
        if not (self.friction >= 0.0 and math.isfinite(self.friction)):
            raise InputError(f"friction coefficient must be finite and >= 0, got {self.friction}")
        for name in ("bond_normal_strength", "bond_shear_strength"):
            v = getattr(self, name)
            if not v > 0.0:
                raise InputError(f"{name} must be > 0 (use inf for unbreakable bonds), got {v}")

    def to_dict(self) -> dict:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, np.ndarray):
                d[k] = "per-particle array"
        return d


@dataclass
class Diagnostics:
    """Counters of what the run did (reported, never silent)."""

    rebuilds: int = 0
    broken_tensile: int = 0
    broken_shear: int = 0
    extra: dict = field(default_factory=dict)


class Simulation:
    """A DEM system on one Warp device.

    Parameters
    ----------
    structure : Structure with positions [m], radii [m], kind, bonds (installed as contact bonds).
    model : ContactModel.
    device : "auto" (CUDA when present), "cpu" or "cuda[:N]".
    dt : time step [s]; default safety * critical step. A dt above the critical step raises.
    safety : fraction of the critical step used when dt is not given.
    skin : neighbour skin [m] (default 0.2 * max radius); candidates are rebuilt only when a
        particle moved or grew by more than skin / 2.
    reach : extra interaction range beyond contact [m] for non-contact force terms.
    capacity : neighbour candidates per particle; contacts : history slots per particle.
        Overflow of either raises CapacityError.
    density_scaling : factor on every mass and inertia (time-step scaling for quasi-static
        protocols); reported in `info()`.
    graph : capture steps in CUDA graphs (CUDA only).
    """

    def __init__(
        self,
        structure: Structure,
        model: ContactModel | None = None,
        *,
        device: str = "auto",
        dt: float | None = None,
        safety: float = 0.2,
        skin: float | None = None,
        reach: float = 0.0,
        capacity: int = 32,
        contacts: int = 16,
        density_scaling: float = 1.0,
        graph: bool = True,
        seed: int = 0,
    ):
        if not isinstance(structure, Structure):
            raise InputError("structure must be a warpgel.Structure")
        self.model = model or ContactModel()
        self.model.validate()
        self.device = _device.resolve(device)
        self.box: Box = structure.box
        self.seed = int(seed)
        self.n = structure.n
        if self.n < 1:
            raise InputError("a simulation needs at least one particle")
        if not (density_scaling > 0 and math.isfinite(density_scaling)):
            raise InputError(f"density_scaling must be finite and > 0, got {density_scaling}")
        if capacity < 1 or contacts < 1:
            raise InputError("capacity and contacts must be at least 1")
        self.density_scaling = float(density_scaling)
        self.safety = float(safety)
        if not (0 < self.safety <= 1):
            raise InputError(f"safety factor must be in (0, 1], got {safety}")
        kind = structure.kind
        self._kind_np = kind.copy()
        kn = _per_particle(self.model.kn, kind, "kn")
        ks = _per_particle(self.model.ks, kind, "ks")
        rho = _per_particle(self.model.density, kind, "density")
        if np.any(kn <= 0):
            raise InputError(
                f"normal stiffness kn must be > 0 (particle {int(np.argmin(kn))} has {kn.min()})"
            )
        if np.any(ks < 0):
            raise InputError(
                f"shear stiffness ks must be >= 0 (particle {int(np.argmin(ks))} has {ks.min()})"
            )
        if np.any(rho <= 0):
            raise InputError(f"density must be > 0 (particle {int(np.argmin(rho))} has {rho.min()})")
        self._rho = rho
        r = structure.radii
        rmax = float(r.max())
        self.skin = 0.2 * rmax if skin is None else float(skin)
        if not (self.skin > 0 and math.isfinite(self.skin)):
            raise InputError(f"skin must be > 0, got {skin}")
        if reach < 0:
            raise InputError(f"reach must be >= 0, got {reach}")
        self.reach = float(reach)
        self.capacity = int(capacity)
        self.n_slots = int(contacts)
        self.L = wp.vec3d(*self.box.L)
        self.periodic = wp.vec3i(*[int(p) for p in self.box.periodic])
        d = self.device
        n = self.n
        self.x = wp.array(structure.positions, dtype=wp.vec3d, device=d)
        self.v = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.w = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.f = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.t = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.f_ext = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.radius = wp.array(r, dtype=wp.float64, device=d)
        self.kn = wp.array(kn, dtype=wp.float64, device=d)
        self.ks = wp.array(ks, dtype=wp.float64, device=d)
        self.kind = wp.array(kind, dtype=wp.int8, device=d)
        self.motion = wp.zeros(n, dtype=wp.int8, device=d)
        self.inv_mass = wp.zeros(n, dtype=wp.float64, device=d)
        self.inv_inertia = wp.zeros(n, dtype=wp.float64, device=d)
        self.x_ref = wp.zeros(n, dtype=wp.vec3d, device=d)
        self.r_ref = wp.zeros(n, dtype=wp.float64, device=d)
        self.cand = wp.full((n, self.capacity), -1, dtype=wp.int32, device=d)
        self.count = wp.zeros(n, dtype=wp.int32, device=d)
        self.partner = wp.full((n, self.n_slots), -1, dtype=wp.int32, device=d)
        self.fs = wp.zeros((n, self.n_slots), dtype=wp.vec3d, device=d)
        self.bond = wp.zeros((n, self.n_slots), dtype=wp.int8, device=d)
        self.rebuild_flag = wp.ones(1, dtype=wp.int32, device=d)
        self.status = wp.zeros(STATUS_SIZE, dtype=wp.int32, device=d)
        self.step_count = 0
        self.time = 0.0
        self.diagnostics = Diagnostics()
        self.force_terms: list = []
        self.integrator = None  # None = damped central difference (DEM)
        self.use_graph = bool(graph)
        self._graphs: dict[int, object] = {}
        self._masses_from_density()
        self._grid = None
        self._grid_rmax = -1.0
        self._ensure_grid()
        self._dt = None
        self.dt = dt if dt is not None else self.safety * self.critical_dt()
        if structure.bonds is not None and len(structure.bonds):
            self.bond_pairs(structure.bonds)

    # ------------------------------------------------------------------ properties
    @property
    def dt(self) -> float:
        """Time step [s]."""
        return self._dt

    @dt.setter
    def dt(self, value: float) -> None:
        value = float(value)
        crit = self.critical_dt()
        if not (value > 0 and math.isfinite(value)):
            raise InputError(f"time step must be finite and > 0, got {value}")
        if value > crit * (1 + 1e-12):
            raise InputError(
                f"time step {value:.4g} s exceeds the critical step {crit:.4g} s (sqrt(m/k) of the "
                "lightest/stiffest particle): lower dt or use density_scaling"
            )
        self._dt = value
        self._graphs.clear()

    def _mat(self):
        contacts, *_ = _kernels()
        m = contacts.Material()
        m.friction = float(self.model.friction)
        m.bond_fn = (
            float(self.model.bond_normal_strength)
            if math.isfinite(self.model.bond_normal_strength)
            else 1e300
        )
        m.bond_fs = (
            float(self.model.bond_shear_strength) if math.isfinite(self.model.bond_shear_strength) else 1e300
        )
        m.dt = float(self._dt)
        return m

    def critical_dt(self) -> float:
        """Critical time step [s]: min over free particles of sqrt(m / max(kn, 2.5 ks)).

        For two equal spheres this is sqrt(m*/Kn) of the pair; 2.5 ks covers the rotational
        mode (I = 2/5 m r^2 with a shear spring at lever arm r).
        """
        im = self.inv_mass.numpy()
        free = (self.motion.numpy() == 0) & (im > 0)
        if not np.any(free):
            return math.inf
        k = np.maximum(self.kn.numpy(), 2.5 * self.ks.numpy())[free]
        return float(np.sqrt(1.0 / (im[free] * k)).min())

    def info(self) -> dict:
        """Run settings to store as provenance."""
        return {
            "n": self.n,
            "device": _device.describe(self.device),
            "dt": self.dt,
            "dt_critical": self.critical_dt(),
            "safety": self.dt / self.critical_dt(),
            "density_scaling": self.density_scaling,
            "skin": self.skin,
            "reach": self.reach,
            "capacity": self.capacity,
            "contact_slots": self.n_slots,
            "box": self.box.to_dict(),
            "model": self.model.to_dict(),
            "seed": self.seed,
            "step": self.step_count,
            "time": self.time,
            "rebuilds": self.diagnostics.rebuilds,
        }

    # ------------------------------------------------------------------ state access (host copies)
    @property
    def positions(self) -> np.ndarray:
        return self.x.numpy().astype(np.float64)

    @positions.setter
    def positions(self, value) -> None:
        x = self.box.wrap(self._checked(value, (self.n, 3), "positions"))
        if not np.all(self.box.inside(x)):
            bad = int(np.flatnonzero(~self.box.inside(x))[0])
            raise InputError(f"particle {bad} lies outside the non-periodic box")
        self.x.assign(x)
        if self._grid is not None and self._grid.occupancy(x) > 0.75 * self._grid.capacity:
            self._new_grid(*self._grid_args, capacity=2 * self._grid.occupancy(x) + 8)
        self.request_rebuild()

    @property
    def velocities(self) -> np.ndarray:
        return self.v.numpy().astype(np.float64)

    @velocities.setter
    def velocities(self, value) -> None:
        self.v.assign(self._checked(value, (self.n, 3), "velocities"))

    @property
    def spins(self) -> np.ndarray:
        return self.w.numpy().astype(np.float64)

    @spins.setter
    def spins(self, value) -> None:
        self.w.assign(self._checked(value, (self.n, 3), "spins"))

    @property
    def forces(self) -> np.ndarray:
        """Forces of the last step (contacts + force terms, without damping) [N]."""
        return self.f.numpy().astype(np.float64)

    @property
    def torques(self) -> np.ndarray:
        return self.t.numpy().astype(np.float64)

    @property
    def radii(self) -> np.ndarray:
        return self.radius.numpy().astype(np.float64)

    @property
    def masses(self) -> np.ndarray:
        im = self.inv_mass.numpy()
        with np.errstate(divide="ignore"):
            return np.where(im > 0, 1.0 / im, np.inf)

    @property
    def kinds(self) -> np.ndarray:
        return self._kind_np.copy()

    def _checked(self, value, shape, name) -> np.ndarray:
        a = np.asarray(value, dtype=np.float64)
        if a.shape != shape:
            a = np.broadcast_to(a, shape)
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name} contain NaN or infinite values")
        return np.ascontiguousarray(a)

    def set_external_force(self, value) -> None:
        """Constant external force per particle [N] ((3,) or (N, 3)), added every step."""
        self.f_ext.assign(self._checked(value, (self.n, 3), "external forces"))

    def set_prescribed(self, mask, velocity=None, spin=None) -> None:
        """Mark particles whose velocity/spin are prescribed (not integrated from forces), e.g.
        wall layers; velocity [m/s] and spin [rad/s] set for the masked ones (default zero)."""
        mask = np.asarray(mask, dtype=bool).reshape(self.n)
        m = self.motion.numpy()
        m[:] = 0
        m[mask] = 1
        self.motion.assign(m)
        if velocity is not None or spin is not None:
            v = self.velocities
            w = self.spins
            v[mask] = 0.0 if velocity is None else velocity
            w[mask] = 0.0 if spin is None else spin
            self.velocities = v
            self.spins = w
        self._graphs.clear()

    def set_radii(self, radii, *, update_mass: bool = True, masses=None) -> None:
        """Change radii [m] between steps (void growth) keeping the contact history.

        Masses follow from density (times density_scaling) unless given explicitly [kg]. The
        time step is re-checked against the new critical step.
        """
        r = self._checked(radii, (self.n,), "radii")
        if np.any(r <= 0):
            raise InputError(f"radii must be positive (particle {int(np.argmin(r))} has {r.min()})")
        self.radius.assign(r)
        if masses is not None:
            self.set_masses(masses)
        elif update_mass:
            self._masses_from_density()
        self._ensure_grid()
        crit = self.critical_dt()
        if self._dt is not None and self._dt > crit * (1 + 1e-12):
            raise InputError(
                f"after the radius change the time step {self._dt:.4g} s exceeds the critical step "
                f"{crit:.4g} s"
            )
        self.request_rebuild()

    def set_masses(self, masses) -> None:
        """Set masses [kg] (inertia 2/5 m r^2), e.g. a floor on the inertia of void particles."""
        m = self._checked(masses, (self.n,), "masses")
        if np.any(m <= 0):
            raise InputError("masses must be positive")
        r = self.radii
        self.inv_mass.assign(1.0 / m)
        self.inv_inertia.assign(1.0 / (0.4 * m * r * r))

    def _masses_from_density(self) -> None:
        r = self.radius.numpy().astype(np.float64)
        m = self._rho * (4.0 / 3.0) * np.pi * r**3 * self.density_scaling
        self.inv_mass.assign(1.0 / m)
        self.inv_inertia.assign(1.0 / (0.4 * m * r * r))

    def zero_velocities(self) -> None:
        _, integ, _, _ = _kernels()
        wp.launch(integ.zero_velocities, self.n, inputs=[self.v, self.w, self.motion], device=self.device)

    def add_force(self, term) -> None:
        """Register a force term: an object with apply(sim) that adds into sim.f / sim.t."""
        self.force_terms.append(term)
        self._graphs.clear()

    # ------------------------------------------------------------------ neighbours
    def request_rebuild(self) -> None:
        self.rebuild_flag.fill_(1)

    def update_neighbors(self) -> None:
        """Rebuild the candidate rows now if a rebuild is pending (host call, outside graphs)."""
        for _ in range(2):  # twice if the check grew the cell list
            if int(self.rebuild_flag.numpy()[0]) == 0:
                return
            self._rebuild()
            self._check_status()

    def _ensure_grid(self) -> None:
        rmax = float(self.radius.numpy().max())
        if self._grid is not None and rmax <= self._grid_rmax:
            return
        # allow some growth before the grid must be remade (void growth)
        self._grid_rmax = rmax * 1.1
        cutoff = 2.0 * self._grid_rmax + self.skin + self.reach
        self._new_grid(cutoff, max_pair_distance=2.0 * rmax + self.skin + self.reach)

    def _new_grid(self, cutoff: float, max_pair_distance: float, capacity: int | None = None) -> None:
        self._grid = CellList(
            self.box,
            cutoff,
            self.n,
            self.device,
            max_pair_distance=max_pair_distance,
            positions=self.x.numpy(),
            capacity=capacity,
        )
        self._grid_args = (cutoff, max_pair_distance)
        self.status[8:9].fill_(0)
        self._graphs.clear()
        self.request_rebuild()

    def _rebuild(self) -> None:
        _, integ, nb, _ = _kernels()
        g = self._grid
        g.build(self.x, self.status)
        wp.launch(
            nb.build_candidates,
            self.n,
            inputs=[
                g.cell_count,
                g.cell_items,
                g.dims_v,
                g.inv_cell,
                self.x,
                self.radius,
                self.L,
                self.periodic,
                float(self.skin + self.reach),
                self.cand,
                self.count,
                self.status,
            ],
            device=self.device,
        )
        wp.launch(
            nb.reset_reference,
            self.n,
            inputs=[self.x, self.radius, self.x_ref, self.r_ref, self.rebuild_flag, self.status],
            device=self.device,
        )

    # ------------------------------------------------------------------ stepping
    def _body(self) -> None:
        """One step as device work only (capturable)."""
        contacts = _kernels()[0]
        wp.capture_if(self.rebuild_flag, on_true=self._rebuild)
        wp.launch(
            contacts.contact_forces,
            self.n,
            inputs=[
                self.x,
                self.v,
                self.w,
                self.radius,
                self.kn,
                self.ks,
                self.cand,
                self.count,
                self.partner,
                self.fs,
                self.bond,
                self.L,
                self.periodic,
                self._mat(),
            ],
            outputs=[self.f, self.t, self.status],
            device=self.device,
        )
        for term in self.force_terms:
            term.apply(self)
        if self.integrator is not None:
            self.integrator.apply(self)
            return
        self.launch_integrate()

    def launch_integrate(self, damping: float | None = None, dt: float | None = None) -> None:
        """Launch the damped central-difference step (device work only, capturable); defaults:
        the model's damping and the simulation's dt. Integrator hooks may reuse it."""
        _, integ, _, _ = _kernels()
        wp.launch(
            integ.integrate,
            self.n,
            inputs=[
                self.x,
                self.v,
                self.w,
                self.f,
                self.t,
                self.f_ext,
                self.inv_mass,
                self.inv_inertia,
                self.motion,
                self.radius,
                self.x_ref,
                self.r_ref,
                float(self.model.damping if damping is None else damping),
                float(self._dt if dt is None else dt),
                0.5 * self.skin,
                self.L,
                self.periodic,
                self.rebuild_flag,
                self.status,
            ],
            device=self.device,
        )

    def _launch_key(self) -> tuple:
        m = self.model
        return (
            self._dt,
            m.friction,
            m.damping,
            m.bond_normal_strength,
            m.bond_shear_strength,
            self.skin,
            self.reach,
            id(self.integrator),
            _hook_key(self.integrator),
            tuple((id(t), _hook_key(t)) for t in self.force_terms),
            id(self._grid),
        )

    def _graph(self, k: int):
        """CUDA graph of k steps (captured on first use; the caller warms modules up first)."""
        g = self._graphs.get(k)
        if g is None:
            with wp.ScopedCapture(device=self.device) as cap:
                for _ in range(k):
                    self._body()
            g = cap.graph
            self._graphs[k] = g
        return g

    def run(self, steps: int, *, chunk: int = 64) -> Simulation:
        """Advance `steps` steps. Errors (overflow, divergence) are checked every chunk.

        On CUDA, full chunks replay a captured graph; the first chunk after any change that
        invalidates graphs runs uncaptured (it loads every kernel module).
        """
        steps = int(steps)
        if steps < 0:
            raise InputError("steps must be >= 0")
        done = 0
        cuda_graph = self.use_graph and wp.get_device(self.device).is_cuda
        key = self._launch_key()
        if key != self._graphs.get("key"):
            # launch parameters are baked into captured graphs: recapture after any change
            self._graphs.clear()
            self._graphs["key"] = key
        while done < steps:
            k = min(chunk, steps - done)
            if cuda_graph and k == chunk and self._graphs.get("warm"):
                try:
                    graph = self._graph(k)
                except Exception as e:  # pragma: no cover - depends on driver support
                    import warnings

                    warnings.warn(f"CUDA graph capture failed ({e}); running without graphs", stacklevel=2)
                    self.use_graph = cuda_graph = False
                    continue
                try:
                    wp.capture_launch(graph)  # the first launch instantiates the graph
                except RuntimeError as e:  # pragma: no cover - depends on driver support
                    import warnings

                    warnings.warn(f"CUDA graph launch failed ({e}); running without graphs", stacklevel=2)
                    self.use_graph = cuda_graph = False
                    self._graphs.clear()
                    continue
            else:
                for _ in range(k):
                    self._body()
                self._graphs["warm"] = True
            done += k
            self.step_count += k
            self.time += k * self._dt
            self._check_status()
        return self

    def step(self) -> Simulation:
        return self.run(1)

    def _check_status(self) -> None:
        s = self.status.numpy()
        if s[8] > self._grid.capacity:
            raise CapacityError(
                f"cell list overflow: {int(s[8])} particles in one neighbour cell, capacity "
                f"{self._grid.capacity} (particles crowded far beyond the initial packing)"
            )
        if s[8] > 0.75 * self._grid.capacity:
            # grow before it overflows; the next step rebuilds with the larger list
            self._new_grid(*self._grid_args, capacity=2 * int(s[8]) + 8)
        if s[1] > 0:
            raise CapacityError(
                f"neighbour capacity exceeded: a particle has {int(s[1])} candidates but capacity is "
                f"{self.capacity}; create the Simulation with a larger capacity= (or a smaller skin)"
            )
        if s[2] > 0:
            raise CapacityError(
                f"contact slots exceeded at particle {int(s[2]) - 1}: more than {self.n_slots} contacts; "
                "create the Simulation with a larger contacts="
            )
        if s[3] > 0:
            raise DivergenceError(
                f"non-finite position or velocity at particle {int(s[3]) - 1} near step {self.step_count}: "
                "the run diverged (time step too large or overlaps too deep?)"
            )
        if s[4] > 0:
            raise DivergenceError(
                f"particle {int(s[4]) - 1} left the non-periodic box near step {self.step_count}"
            )
        self.diagnostics.broken_tensile = int(s[5])
        self.diagnostics.broken_shear = int(s[6])
        self.diagnostics.rebuilds = int(s[7])

    # ------------------------------------------------------------------ bonds
    def install_bonds(self, tolerance: float = 0.01, kinds=(0,)) -> int:
        """Bond every pair of the given kinds with centre distance < (1 + tol)(r_i + r_j).

        Returns the number of bonds afterwards. tolerance must not exceed skin / (2 r_max).
        """
        contacts, *_ = _kernels()
        r = self.radii
        if tolerance < 0 or tolerance * 2 * r.max() > self.skin + self.reach:
            raise InputError(f"bond tolerance {tolerance} must be in [0, skin / (2 r_max)]")
        mask = 0
        for k in kinds:
            mask |= 1 << int(k)
        self._rebuild()
        wp.launch(
            contacts.install_bonds,
            self.n,
            inputs=[
                self.x,
                self.radius,
                self.kind,
                self.cand,
                self.count,
                self.partner,
                self.fs,
                self.bond,
                self.L,
                self.periodic,
                float(tolerance),
                mask,
                self.status,
            ],
            device=self.device,
        )
        self._check_status()
        return self.n_bonds

    def bond_pairs(self, pairs) -> None:
        """Install contact bonds between the listed pairs (M, 2) (any distance)."""
        contacts, *_ = _kernels()
        p = np.asarray(pairs, dtype=np.int32).reshape(-1, 2)
        if p.size == 0:
            return
        if p.min() < 0 or p.max() >= self.n or np.any(p[:, 0] == p[:, 1]):
            raise InputError("bond pairs must be distinct particle indices in [0, N)")
        # one launch per "colour" so that no two threads write the same row
        remaining = np.unique(np.sort(p, axis=1), axis=0)
        while len(remaining):
            used = np.zeros(self.n, dtype=bool)
            take = np.zeros(len(remaining), dtype=bool)
            for q, (a, b) in enumerate(remaining):
                if not used[a] and not used[b]:
                    used[a] = used[b] = True
                    take[q] = True
            batch = wp.array(remaining[take], dtype=wp.int32, device=self.device)
            wp.launch(
                contacts.bond_pairs,
                len(batch),
                inputs=[batch, self.partner, self.fs, self.bond, self.status],
                device=self.device,
            )
            remaining = remaining[~take]
        self._check_status()

    def bonds(self) -> np.ndarray:
        """Intact bonds as (M, 2) int32 pairs (i < j)."""
        part = self.partner.numpy()
        b = self.bond.numpy()
        i, s = np.nonzero((b != 0) & (part >= 0))
        j = part[i, s]
        keep = i < j
        return np.stack([i[keep], j[keep]], axis=1).astype(np.int32)

    @property
    def n_bonds(self) -> int:
        return len(self.bonds())

    @property
    def broken_bonds(self) -> dict:
        """Bonds broken so far: {'tensile': n, 'shear': n}."""
        s = self.status.numpy()
        return {"tensile": int(s[5]), "shear": int(s[6])}

    # ------------------------------------------------------------------ observables
    def kinetic_energy(self) -> tuple[float, float]:
        """(translational, rotational) kinetic energy [J] of the half-step velocities."""
        _, integ, _, _ = _kernels()
        ke_t = wp.zeros(self.n, dtype=wp.float64, device=self.device)
        ke_r = wp.zeros(self.n, dtype=wp.float64, device=self.device)
        wp.launch(
            integ.kinetic,
            self.n,
            inputs=[self.v, self.w, self.inv_mass, self.inv_inertia, ke_t, ke_r],
            device=self.device,
        )
        return float(np.sum(ke_t.numpy())), float(np.sum(ke_r.numpy()))

    def _contact_state(self):
        contacts, *_ = _kernels()
        strain = wp.zeros(self.n, dtype=wp.float64, device=self.device)
        fsum = wp.zeros(self.n, dtype=wp.float64, device=self.device)
        nc = wp.zeros(self.n, dtype=wp.int32, device=self.device)
        wp.launch(
            contacts.contact_observables,
            self.n,
            inputs=[
                self.x,
                self.v,
                self.w,
                self.radius,
                self.kn,
                self.ks,
                self.partner,
                self.fs,
                self.bond,
                self.L,
                self.periodic,
                strain,
                fsum,
                nc,
            ],
            device=self.device,
        )
        return strain.numpy(), fsum.numpy(), nc.numpy()

    def strain_energy(self) -> float:
        """Elastic energy stored in contacts and bonds [J]: sum Fn^2/(2Kn) + |Fs|^2/(2Ks)."""
        return float(np.sum(self._contact_state()[0]))

    def unbalanced_force_ratio(self) -> float:
        """Mean |net force| over free particles / mean |contact force| over contacts.

        The net force is that of the last step (contacts + terms + external). Returns inf if
        no contact carries force.
        """
        _, fsum, nc = self._contact_state()
        free = self.motion.numpy() == 0
        fnet = np.linalg.norm(self.forces + self.f_ext.numpy(), axis=1)[free]
        total_c = nc.sum()
        if total_c == 0:
            return math.inf
        mean_c = fsum.sum() / total_c
        return float(fnet.mean() / mean_c) if mean_c > 0 else math.inf

    def contacts(self) -> dict:
        """Contact list (each contact once, i < j): i, j, normal_force [N] (+ compression),
        shear_force (M, 3) [N, on i], overlap [m] (negative = gap), bonded (bool).

        The list holds the contacts active at the last force evaluation (with their stored
        shear force); overlap and normal force are evaluated at the current positions.
        """
        contacts, *_ = _kernels()
        fn = wp.zeros((self.n, self.n_slots), dtype=wp.float64, device=self.device)
        ov = wp.zeros((self.n, self.n_slots), dtype=wp.float64, device=self.device)
        wp.launch(
            contacts.export_contacts,
            self.n,
            inputs=[
                self.x,
                self.radius,
                self.kn,
                self.partner,
                self.fs,
                self.bond,
                self.L,
                self.periodic,
                fn,
                ov,
            ],
            device=self.device,
        )
        part = self.partner.numpy()
        i, s = np.nonzero(part >= 0)
        j = part[i, s]
        keep = i < j
        i, s, j = i[keep], s[keep], j[keep]
        return {
            "i": i.astype(np.int64),
            "j": j.astype(np.int64),
            "normal_force": fn.numpy()[i, s],
            "shear_force": self.fs.numpy()[i, s].astype(np.float64),
            "overlap": ov.numpy()[i, s],
            "bonded": self.bond.numpy()[i, s] != 0,
        }

    def coordination(self, tolerance: float = 0.01, kinds=(0,)) -> float:
        """Mean coordination number: neighbours of the given kinds within (1 + eps)(r_i + r_j)
        (thesis d_eps = (1 + eps) 2 r_S), averaged over particles of those kinds."""
        z = self.coordination_numbers(tolerance, kinds)
        return float(z.mean()) if z.size else 0.0

    def coordination_numbers(self, tolerance: float = 0.01, kinds=(0,)) -> np.ndarray:
        """Per-particle coordination numbers of the particles of the given kinds."""
        from scipy.spatial import cKDTree

        sel = np.isin(self._kind_np, np.asarray(kinds))
        xs, rs = self.positions[sel], self.radii[sel]
        if xs.shape[0] == 0:
            return np.zeros(0)
        L = self.box.L
        # a non-periodic axis becomes periodic with a period far beyond the particles
        boxsize = np.where(self.box.periodic, L, 10.0 * (L + np.abs(xs).max()))
        tree = cKDTree(np.mod(xs, boxsize), boxsize=boxsize)
        pairs = tree.query_pairs(2 * (1 + tolerance) * rs.max(), output_type="ndarray")
        z = np.zeros(xs.shape[0])
        if len(pairs):
            dist = np.linalg.norm(self.box.minimum_image(xs[pairs[:, 1]] - xs[pairs[:, 0]]), axis=1)
            ok = dist < (1 + tolerance) * (rs[pairs[:, 0]] + rs[pairs[:, 1]])
            z += np.bincount(pairs[ok, 0], minlength=xs.shape[0]) + np.bincount(
                pairs[ok, 1], minlength=xs.shape[0]
            )
        return z

    def particle_stress(self) -> np.ndarray:
        """Per-particle stress tensors (N, 3, 3) [Pa], tension positive: (1/V_i) sum x_c (x) F_c."""
        *_, stress = _kernels()
        out = wp.zeros(self.n, dtype=wp.mat33d, device=self.device)
        wp.launch(
            stress.particle_stress,
            self.n,
            inputs=[
                self.x,
                self.radius,
                self.kn,
                self.partner,
                self.fs,
                self.bond,
                self.L,
                self.periodic,
                out,
            ],
            device=self.device,
        )
        r = self.radii
        return out.numpy().astype(np.float64) / (4.0 / 3.0 * np.pi * r**3)[:, None, None]

    def stress(self) -> np.ndarray:
        """Average stress of the box (3, 3) [Pa]: sum_i V_i sigma_i / V_box (tension positive)."""
        r = self.radii
        vol = 4.0 / 3.0 * np.pi * r**3
        return np.einsum("i,ijk->jk", vol, self.particle_stress()) / self.box.volume

    def structure(self, mask=None) -> Structure:
        """Current configuration (optionally a subset) as a Structure with intact bonds."""
        s = Structure(self.positions, self.radii, self.box, self._kind_np.copy(), self.bonds())
        return s if mask is None else s.select(mask)

    # ------------------------------------------------------------------ checkpoints
    STATE_ARRAYS = (
        "x",
        "v",
        "w",
        "f_ext",
        "radius",
        "kn",
        "ks",
        "kind",
        "motion",
        "inv_mass",
        "inv_inertia",
        "partner",
        "fs",
        "bond",
        "status",
    )

    def state_dict(self) -> dict:
        """Everything needed to resume bit-identically (host arrays + scalars)."""
        d = {name: getattr(self, name).numpy().copy() for name in self.STATE_ARRAYS}
        d["rho"] = self._rho.copy()
        d["scalars"] = {
            "step": self.step_count,
            "time": self.time,
            "dt": self._dt,
            "seed": self.seed,
            "skin": self.skin,
            "reach": self.reach,
            "capacity": self.capacity,
            "contacts": self.n_slots,
            "density_scaling": self.density_scaling,
            "safety": self.safety,
            "rebuilds": self.diagnostics.rebuilds,
        }
        return d

    def load_state(self, d: dict) -> None:
        for name in self.STATE_ARRAYS:
            arr = getattr(self, name)
            val = np.asarray(d[name])
            if name == "status" and val.shape == (8,):  # written before the cell-list slot existed
                val = np.concatenate([val, [0]]).astype(val.dtype)
            expect = tuple(arr.shape) + ((3,) if arr.dtype == wp.vec3d else ())
            if val.shape != expect:
                raise InputError(f"checkpoint array {name} has shape {val.shape}, expected {expect}")
            arr.assign(val)
        self._rho = np.asarray(d["rho"], dtype=np.float64)
        sc = d["scalars"]
        self.step_count = int(sc["step"])
        self.time = float(sc["time"])
        self._dt = float(sc["dt"])
        self._graphs.clear()
        self._ensure_grid()
        self.request_rebuild()

    def save_checkpoint(self, path, **write_kw):
        from .io import checkpoint

        return checkpoint.save(path, self, **write_kw)

    @classmethod
    def from_checkpoint(cls, path, device: str = "auto", **kw) -> Simulation:
        from .io import checkpoint

        return checkpoint.load(path, device=device, **kw)
