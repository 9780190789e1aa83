"""Simulation: the DEM engine's orchestrator (state, tables, seams, graphs; no physics of its own).

All public quantities are SI: m, kg, s, N, J, Pa. The step order is in `Simulation`'s
docstring; docs/engine.md describes the seams, the status slots and table growth.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from .. import device as _device
from ..box import Box
from ..errors import InputError
from ..structure import Structure
from . import checkpoint as _ckpt
from .blocks import particle_block
from .bonds import Bonds
from .contacts import ContactTable, contact_forces, pair_pass
from .geometry import Geometry
from .graphs import GraphCache
from .integrators import DampedLeapfrog
from .loops import loop_ok, run_until
from .model import ContactModel
from .neighbors import NeighborList
from .observables import Observables, Probe
from .options import FUSE_MAX_N, StepOptions, env_switch
from .seams import ForceTerm, Integrator, StepContext
from .state import ParticleState, StateAccess
from .status import Diagnostics, Status
from .status import check as _status_check


def _check_settings(n, density_scaling, capacity, contacts, safety) -> None:
    if n < 1:
        raise InputError("a simulation needs at least one particle")
    if not (density_scaling > 0 and math.isfinite(density_scaling)):
        raise InputError(f"density_scaling must be finite and > 0, got {density_scaling}")
    if capacity < 1 or contacts < 1:
        raise InputError("capacity and contacts must be at least 1")
    if max(capacity * n, contacts) >= 2**31:  # a Warp array dimension is a signed 32-bit integer
        raise InputError(
            f"{max(capacity, contacts):.3g} neighbour or contact slots per particle: the system is far "
            "too dilute or its particle sizes too different (check phi, q_max, capacity, contacts)"
        )
    if not (0 < float(safety) <= 1):
        raise InputError(f"safety factor must be in (0, 1], got {safety}")


class Simulation(StateAccess, Geometry, Bonds, StepOptions, Observables):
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
    capacity : room for neighbour candidates per particle (mean) until the first rebuild,
        which sizes the compact candidate rows with the pair table (two entries per pair
        entry: warpgel/engine/neighbors.py); contacts : initial contact slots per particle.
        Both tables grow by themselves (docs/engine.md); an overflow between two checks
        raises CapacityError.
    density_scaling : factor on every mass and inertia (time-step scaling for quasi-static
        protocols); reported in `info()`.
    graph : capture steps in CUDA graphs (CUDA only).
    seed : the run's seed (counter-based noise is f(seed, step, particle)).
    resort : re-sort the device arrays along a Morton curve every `resort` neighbour rebuilds
        (0: never); ids stay labels, results do not change (warpgel/engine/resort.py).

    One step (`step`; `run` repeats it, and a captured CUDA graph replays it)::

        if neighbors.flag:                      # a particle moved/grew more than skin / 2
            cell list <- x; candidate rows <- pairs with gap < skin + reach (id-sorted);
            pair table: closed pairs freed, new candidate pairs entered
        pair pass: each pair once (linear law, Coulomb slip, bonds), history updated
        gather: f, t <- each particle's contacts in slot order
        for term in force_terms: term.apply(ctx)   # ForceTerm: adds into f / t
        integrator.apply(ctx)                      # Integrator: v, w, x via commit_position

    (with no force term, gather and integrator are one kernel: `fuse`; on the CPU, pair pass
    and gather are one ordered loop: `serial`)

    then, after every chunk of steps, on the host: one status read -> CapacityError /
    DivergenceError, tables grown when their fullest row passes 75 % (history kept),
    counters into `diagnostics`. Host access to the state (positions, velocities, ...) and
    the observables are the StateAccess (state.py) and Observables (observables.py) mixins.
    """

    STATE_ARRAYS = tuple(_ckpt.STATE_ARRAYS)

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
        resort: int = 0,
    ):
        if not isinstance(structure, Structure):
            raise InputError("structure must be a warpgel.Structure")
        self.model = model or ContactModel()
        self.model.validate()
        self.device = _device.resolve(device)
        self.box: Box = structure.box
        self.seed = int(seed)
        self.n = structure.n
        _check_settings(self.n, density_scaling, capacity, contacts, safety)
        self.safety = float(safety)
        kn, ks, rho = self.model.resolve(structure.kind)
        skin_m = 0.2 * float(structure.radii.max()) if skin is None else float(skin)
        if not (skin_m > 0 and math.isfinite(skin_m)):
            raise InputError(f"skin must be > 0, got {skin}")
        if reach < 0:
            raise InputError(f"reach must be >= 0, got {reach}")
        self.L = wp.vec3d(*self.box.L)
        self.periodic = wp.vec3i(*[int(p) for p in self.box.periodic])
        self.state = ParticleState(structure, kn, ks, rho, density_scaling, self.device)
        self.status = Status(self.device)
        self.table = ContactTable(self.n, int(contacts), self.device)
        self.neighbors = NeighborList(
            self.box,
            self.n,
            self.device,
            skin=skin_m,
            reach=float(reach),
            capacity=int(capacity),
            status=self.status.array,
        )
        self.table.on_change = self.neighbors.on_change = self.state.on_change = self._invalidate
        self.step_count = 0
        self.time = 0.0
        self.diagnostics = Diagnostics()
        self.force_terms: list = []
        self._integrator = DampedLeapfrog()
        self.use_graph = bool(graph)
        self._graphs = GraphCache()
        self._ctxs: dict[int, StepContext] = {}  # by position buffer (fused steps swap them)
        cuda = wp.get_device(self.device).is_cuda
        self._fuse = cuda and self.n < FUSE_MAX_N  # StepOptions.fuse: why not on the CPU or at large N
        self._serial = not cuda  # StepOptions.serial: the CPU runs the contacts as one loop
        self._fusing = False
        self._probe: Probe | None = None
        self._loop: wp.array | None = None  # device-loop flag, chunk count and budget (engine/loops.py)
        # runs repeat their chunks, and relaxations their checks, as device loops (engine/loops.py);
        # off until measured on a GPU: WARPGEL_DEVICE_LOOPS=1 turns it on
        self.device_loops = env_switch("WARPGEL_DEVICE_LOOPS", False)
        # the integrator may take the last force term's gather into its kernel (BD: the DLVO
        # gather in the Brownian step; the same bits); WARPGEL_FUSE_TERMS=0 keeps them apart
        self.fuse_terms = env_switch("WARPGEL_FUSE_TERMS", True)
        self._dt: float | None = None
        self.resort_every = int(resort)
        self._resort_at = 0
        self.neighbors.ensure_grid(self.state.radius, self.state.x)
        self.dt = dt if dt is not None else self.safety * self.critical_dt()
        if structure.bonds is not None and len(structure.bonds):
            self.bond_pairs(structure.bonds)

    # ------------------------------------------------------------------ settings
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
        self._invalidate()

    def critical_dt(self) -> float:
        """Critical time step [s]: min over free particles of sqrt(m / max(kn, 2.5 ks)).

        For two equal spheres this is sqrt(m*/kn_pair) of the pair; 2.5 ks covers the
        rotational mode (I = 2/5 m r^2 with a shear spring at lever arm r).
        """
        return self.state.critical_dt()

    skin = property(lambda self: self.neighbors.skin, doc="Neighbour skin [m].")
    reach = property(lambda self: self.neighbors.reach, doc="Interaction range beyond contact [m].")
    capacity = property(lambda self: self.neighbors.capacity, doc="Candidate room per particle (mean).")
    n_slots = property(lambda self: self.table.slots, doc="Contact slots per particle.")
    density_scaling = property(lambda self: self.state.density_scaling, doc="Mass scaling factor.")

    def info(self) -> dict:
        """Run settings to store as provenance."""
        return _ckpt.info(self)

    @property
    def ctx(self) -> StepContext:
        """The StepContext of the current arrays and settings (rebuilt after any change)."""
        ctx = self._ctxs.get(id(self.state.x))
        if ctx is None:
            ctx = self._ctxs[id(self.state.x)] = StepContext(
                particles=self.state.struct(),
                contacts=self.table.struct(),
                candidates=self.neighbors.struct(),
                L=self.L,
                periodic=self.periodic,
                dt=float(self._dt),
                half_skin=0.5 * self.skin,
                damping=float(self.model.damping),
                material=self.model.material(self._dt),
                rebuild=self.neighbors.flag,
                status=self.status.array,
                device=self.device,
                n=self.n,
                block=particle_block(self.device, self.n),
            )
        return ctx

    def _invalidate(self) -> None:
        """Drop captured graphs and the step context (an array, dt or a launch scalar changed)."""
        self._graphs.clear()
        self._ctxs.clear()

    # ------------------------------------------------------------------ seams
    def add_force(self, term: ForceTerm) -> None:
        """Register a ForceTerm (apply(ctx) adds into f / t; see warpgel.engine.seams)."""
        if not isinstance(term, ForceTerm):
            raise InputError(
                f"a force term needs apply(ctx) and launch_key() (the ForceTerm protocol), got "
                f"{type(term).__name__}"
            )
        self.force_terms.append(term)
        self._invalidate()

    @property
    def integrator(self) -> Integrator:
        """The Integrator closing every step (default DampedLeapfrog(): the model's damping)."""
        return self._integrator

    @integrator.setter
    def integrator(self, value: Integrator) -> None:
        if not isinstance(value, Integrator):
            raise InputError(
                f"integrator must follow the Integrator protocol (apply(ctx), launch_key()), got "
                f"{type(value).__name__}; the default is warpgel.engine.DampedLeapfrog()"
            )
        self._integrator = value

    # ------------------------------------------------------------------ neighbours and tables
    def request_rebuild(self) -> None:
        self.neighbors.request()

    def update_neighbors(self) -> None:
        """Rebuild the candidate rows and the pair table now if a rebuild is pending (host
        call, outside graphs). Candidate entries or a pair table too small for the new
        candidates grow and the rebuild is repeated (inside a run such an overflow raises
        CapacityError)."""
        self.neighbors.host_request = False
        for _ in range(6):  # again if the check grew the cell list, the candidates or the pairs
            if not self.neighbors.pending():
                return
            self._rebuild()
            if self.neighbors.fit(self.status, self.table.pair_capacity) or self.table.fit_pairs(self.status):
                self.request_rebuild()
                continue
            self._check_status()

    def grow_tables(self, capacity: int | None = None, contacts: int | None = None) -> None:
        """Enlarge the neighbour candidate entries to `capacity` per particle (capacity x N in
        all) and the contact rows to `contacts` slots (None keeps a table); history kept,
        graphs dropped, a rebuild requested. Growth changes no result (padding at the row
        end); shrinking raises."""
        for name, v in (("capacity", capacity), ("contacts", contacts)):
            if v is not None and not (isinstance(v, int | np.integer) and v >= 1):
                raise InputError(f"grow_tables: {name} must be an integer >= 1, got {v!r}")
        if capacity is not None:
            self.neighbors.resize(capacity)
        if contacts is not None:
            self.table.resize(contacts, dependents=[*self.force_terms, self._integrator])
        self.request_rebuild()

    def _check_status(self) -> None:
        _status_check(self)

    def _rebuild(self) -> None:
        ctx = self.ctx
        self.neighbors.build(ctx)
        self.table.update(ctx, self.neighbors.grid.cell_items)  # its ids are spent: scratch
        if self.state.perm is not None:  # candidates in id order (warpgel/engine/resort.py)
            from ..kernels import neighbors as nb

            args = [ctx.particles, ctx.candidates, ctx.contacts]
            wp.launch(nb.sort_rows_by_label, self.n, inputs=args, device=self.device)

    # ------------------------------------------------------------------ stepping
    def _body(self) -> None:
        """One step as device work only (capturable); the order is in the class docstring."""
        ctx = self.ctx
        wp.capture_if(ctx.rebuild, on_true=self._rebuild)
        if self._fusing:  # gather + integrator in one kernel; positions into the other buffer
            pair_pass(ctx)
            self._integrator.fuse(ctx, self.state.spare_positions())
            self.state.swap_positions()
            return
        contact_forces(ctx, serial=self._serial)
        terms, last = self.force_terms, None
        if self.fuse_terms and terms and getattr(self._integrator, "fuses_with", lambda t: False)(terms[-1]):
            terms, last = terms[:-1], terms[-1]  # the last term's gather runs in the integrator's kernel
        for term in terms:
            term.apply(ctx)
        if last is None:
            self._integrator.apply(ctx)
        else:
            self._integrator.apply_with(ctx, last)

    def _launch_key(self) -> tuple:
        return (
            self._dt,
            *self.model.launch_key(),
            self.skin,
            self.reach,
            id(self._integrator),
            self._integrator.launch_key(),
            tuple((id(t), t.launch_key()) for t in self.force_terms),
            id(self.neighbors.grid),
            self._fusing,
            self._serial,
            self.fuse_terms,
        )

    def run(self, steps: int, *, chunk: int = 64) -> Simulation:
        """Advance `steps` steps (the order is in the class docstring); errors (overflow,
        divergence) are checked and the tables grown after every chunk of steps.

        On CUDA, full chunks replay a captured graph; the first chunk after any change that
        invalidates graphs runs uncaptured (it loads every kernel module).
        """
        steps = int(steps)
        if steps < 0:
            raise InputError("steps must be >= 0")
        cuda_graph, key = self._prepare(chunk)
        done = 0
        while done < steps:
            k = min(chunk, steps - done)
            if self.device_loops and steps - done >= 2 * chunk and loop_ok(self, chunk):
                done += chunk * run_until(self, chunk, (steps - done) // chunk, clock=chunk)
                continue
            if cuda_graph and k == chunk and self._graphs.warm:
                x_before = self.state.x
                if not self._graphs.replay(k, self._body, self.device, start=x_before.ptr):
                    if self.state.x is not x_before:  # a capture that failed half-way
                        self.state.swap_positions()
                    self.use_graph = cuda_graph = False
                    continue
            else:
                for _ in range(k):
                    self._body()
                self._graphs.warm = True
                self._graphs.uncaptured_steps += k if cuda_graph else 0
            done += k
            self.step_count += k
            self.time += k * self._dt
            self._check_status()
            if self._resort_due():
                self.resort()
                self._graphs.key = key
        return self

    def _prepare(self, chunk: int) -> tuple[bool, tuple]:
        """Before chunks of `chunk` steps (run, device loops): host changes (radii, positions,
        a checkpoint) rebuilt, the fused step decided, the graphs dropped when a launch
        parameter changed (they bake them in). Returns (graphs on CUDA, the launch key)."""
        if self.neighbors.host_request:
            self.update_neighbors()
        cuda_graph = self.use_graph and wp.get_device(self.device).is_cuda
        self._fusing = self._fusable(int(chunk), cuda_graph)
        key = self._launch_key()
        if key != self._graphs.key:
            self._invalidate()
            self._graphs.key = key
        return cuda_graph, key

    def step(self) -> Simulation:
        return self.run(1)

    def run_until(self, chunk: int, max_chunks: int, decide=None, key=()) -> int:
        """Up to max_chunks chunks of `chunk` steps as one device loop, stopped by the kernels
        decide(ctx, loop) enqueues after each chunk (warpgel/engine/loops.py); returns the
        chunks run."""
        return run_until(self, chunk, max_chunks, decide, key)

    @property
    def graph_counts(self) -> dict:
        """CUDA-graph work so far: {"rebuilds", "graph_captures", "uncaptured_steps"} (the
        last two stay 0 without graphs); what a protocol's wall time beyond its steps goes to."""
        g = self._graphs
        return {
            "rebuilds": int(self.diagnostics.rebuilds),
            "graph_captures": g.captures,
            "uncaptured_steps": g.uncaptured_steps,
        }

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict:
        """Everything needed to resume bit-identically (host arrays + scalars)."""
        return _ckpt.state_dict(self)

    def load_state(self, d: dict) -> None:
        from .resort import unsort

        unsort(self)
        _ckpt.load_state(self, d)
        sc = d["scalars"]
        self.step_count = int(sc["step"])
        self.time = float(sc["time"])
        self._dt = float(sc["dt"])
        self._invalidate()
        self.neighbors.ensure_grid(self.state.radius, self.state.x)
        self.request_rebuild()

    def save_checkpoint(self, path, **write_kw):
        from ..io import checkpoint

        return checkpoint.save(path, self, **write_kw)

    @classmethod
    def from_checkpoint(cls, path, device: str = "auto", **kw) -> Simulation:
        from ..io import checkpoint

        return checkpoint.load(path, device=device, **kw)
