"""The engine's extension seams: ForceTerm and Integrator, and the StepContext they receive.

A step (warpgel.engine.Simulation.step) runs: neighbour rebuild if flagged, contact forces,
every ForceTerm, then the one Integrator. Both seams do device work only in `apply(ctx)`
(no host reads: the step is captured into CUDA graphs and replayed), and report the host
scalars they bake into their launches through `launch_key()`: the Simulation recaptures
its graphs whenever a key changes, so such attributes may be changed between runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable


@dataclass(frozen=True)
class StepContext:
    """What a force term or integrator may touch during one step (Warp objects, SI units).

    particles: kernels.tables.Particles (x, v, w, f, t, f_ext, radius, kn, ks, inv_mass,
        inv_inertia, kind, motion, label, rank); contacts: kernels.tables.ContactRows (slot
        rows of pair ids, the pair table pa, pb, fs, state); candidates:
        kernels.tables.Candidates (compact rows of pair ids: start, count, items; x_ref);
    L: box edges (vec3d) [m]; periodic: vec3i; dt: time step [s]; half_skin: skin / 2 [m]
        (commit_position's rebuild threshold); damping: the ContactModel's local damping
        alpha [-]; material: kernels.contacts.Material of the contact law;
    rebuild: the neighbour rebuild flag int32[1]; status: the status array
        (kernels/status.py names its slots); device: Warp device name; n: particle count;
    block: threads per block of the per-particle launches (warpgel.engine.blocks; None:
        Warp's default).

    The Simulation builds a new context whenever it replaces an array (table growth), dt
    changes or a launch key changes; never keep one across runs (use `sim.ctx`).
    """

    particles: Any
    contacts: Any
    candidates: Any
    L: Any
    periodic: Any
    dt: float
    half_skin: float
    damping: float
    material: Any
    rebuild: Any
    status: Any
    device: str
    n: int
    block: int | None = None

    def tables(self) -> list:
        """[particles, candidates, contacts, L, periodic]: the leading arguments of the
        kernels that walk candidate and contact rows (contact_forces, install_bonds,
        dlvo_forces)."""
        return [self.particles, self.candidates, self.contacts, self.L, self.periodic]


@runtime_checkable
class ForceTerm(Protocol):
    """A force added after the contact forces of every step (e.g. DLVOForce, BondBending).

    apply(ctx): device work only (capturable). May read anything in ctx; adds into
        ctx.particles.f and / or ctx.particles.t of the particles it is given (never assigns
        them: the contact forces were written first); may open contacts or bonds in
        ctx.contacts through kernels.contacts.claim_slot (both particles' threads writing
        the same pair state) and flag ctx.status; never writes x, v, w, the candidate rows
        or the rebuild flag.
    launch_key() -> tuple: the host scalars baked into its launches.

    Optional: resize(slots) for terms with per-slot state (called when the slot rows grow;
    keep every entry, pad the new slots as never used); reorder(order, flipped, sim) for
    per-particle state (a spatial re-sort: warpgel/engine/resort.py); state() -> dict and
    load_state(dict) for checkpoints. With a force term registered, the contact gather and
    the integrator are not fused.
    """

    def apply(self, ctx: StepContext) -> None: ...

    def launch_key(self) -> tuple: ...


@runtime_checkable
class Integrator(Protocol):
    """The time integration closing every step (DampedLeapfrog, QuickMin, Descent,
    BrownianIntegrator).

    apply(ctx): device work only (capturable). Reads f, t (this step's forces), f_ext and the
        particle properties; writes v, w of integrated particles (motion 0; prescribed ones
        keep theirs) and x of every particle, each position through the shared
        kernels.integrate.commit_position (wrap into the box, NON_FINITE / LEFT_BOX flags,
        rebuild flag when a particle moved more than ctx.half_skin). Never writes f, t or the
        contact rows. The kernels' argument list is (P, N, <own>, half_skin, L, periodic,
        rebuild, status): warpgel.engine.integrators.launch writes it.
    launch_key() -> tuple: the host scalars baked into its launches.

    Optional: fuses_with(term) -> bool and apply_with(ctx, term): the gather of the step's
    last force term inside the integrator's own kernel (BrownianIntegrator with DLVOForce),
    called instead of term.apply(ctx) and apply(ctx) while Simulation.fuse_terms is on; same
    bits.
    """

    def apply(self, ctx: StepContext) -> None: ...

    def launch_key(self) -> tuple: ...
