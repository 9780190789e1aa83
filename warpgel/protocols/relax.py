"""Relaxation: run engine steps until the system is static, with documented stop rules.

A relaxation is a loop over ``sim.run(check_every)`` chunks (CUDA-graph replays on a GPU);
after each chunk one observable pass (``sim.observe``) reduces the state *on the device*
(kernels/relax.py: a fixed-order two-kernel reduction) and copies NCOL numbers to the
host. Nothing else syncs the host inside a relaxation.

Three dynamics (``mode``), each an engine integrator (warpgel.engine.integrators) so the
whole loop stays capturable; `MODES` maps a mode name to its class:

- ``"quickmin"`` (default): per-particle quick-min energy minimisation (`QuickMin`): before
  each leapfrog step a particle keeps only the part of its velocity along its net force,
  none if it points uphill. Particles roll downhill with momentum but stop at once in free
  flight. It ends in a local energy minimum, the quasi-static state the thesis'
  equilibrations aim at, much faster than plain descent.
- ``"descent"`` (`Descent`): velocities and spins set to zero after every step (the
  relaxation of thesis sec. 8.2.2). A step moves a particle by F dt^2 / m: steepest descent
  of the elastic energy; robust, slow near jamming.
- ``"damped"`` (`DampedLeapfrog`, the engine's default): central difference with Cundall
  local damping (alpha). Local damping is proportional to |F|, so particles in free flight
  are not damped at all: below jamming the kinetic energy of the "gas" decays only through
  collisions, slowly.

Stop rules (tolerances dimensionless, lengths in units of ``length``, by default the largest
radius of the measured kinds; forces relative to the mean contact force):

- ``balanced``: a contact network carries load and is in equilibrium: the unbalanced force
  ratio R = mean |F_net| over the free particles that touch something / mean |F_contact|
  is at most ``force_ratio``. Below jamming isolated colliding pairs have R ~ 1, so the
  rule only ends relaxations of load-bearing networks.
- ``free`` (below jamming): no contact is left to relax: the largest overlap is at most
  ``overlap`` * length (or the mean overlap with ``use_mean_overlap``), and the kinetic
  energy per particle is at most 1/2 k_ref (``kinetic`` * length)^2 (k_ref: the largest
  normal stiffness of the kinds measured). In ``descent`` mode the kinetic energy is zero
  at every check, so only the overlap matters.
- ``steps``: a fixed number of steps (no criterion), for comparisons with fixed-cycle codes.
- ``cap``: ``max_steps`` reached without a rule holding; reported, never silent.

No rule is tested before ``min_steps`` (at least one step: contacts enter the engine's
history table at a force evaluation, so a check right after a radius change would miss them).

Events (protocols/events.py): a Relax is a protocol like the others; recorders subscribed
with ``relax.subscribe(rec)`` receive ``start``, one ``chunk`` per check (values: the
observation, stage "relax", index: the check number) and ``end`` (data["result"]: the
RelaxResult). A fixed relaxation (``steps``) with subscribers runs in ``check_every``
blocks with a chunk event after each; without subscribers it is one ``sim.run(steps)``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import warp as wp

from ..engine.integrators import DampedLeapfrog, Descent, QuickMin
from ..errors import InputError
from .events import EventBus

# the one place a relaxation mode name maps to its integrator class
MODES = {"quickmin": QuickMin, "descent": Descent, "damped": DampedLeapfrog}
# old names of the integrator hooks (before they moved to warpgel.engine)
QuickMinIntegrator = QuickMin
DescentIntegrator = Descent


def mode_integrator(mode: str) -> type:
    """The integrator class of a relaxation mode; InputError listing the modes otherwise."""
    try:
        return MODES[mode]
    except (KeyError, TypeError):
        raise InputError(f"relax mode must be one of {', '.join(MODES)}, got {mode!r}") from None


@dataclass(frozen=True)
class RelaxState:
    """One observation of a simulation (all SI).

    force_ratio: mean |F_net| over free particles with at least one force-carrying contact
    divided by the mean contact force (0 when no contact carries force).
    force_ratio_all: the same numerator averaged over all free particles (PFC3D's ratio).
    """

    step: int
    force_ratio: float
    force_ratio_all: float
    kinetic_energy: float
    kinetic_per_particle: float
    strain_energy: float
    mean_overlap: float
    max_overlap: float
    contacts_per_particle: float
    n: int

    def to_dict(self) -> dict:
        return asdict(self)


def measure(sim, kinds=None) -> RelaxState:
    """Observe `sim` (reduced on the device). kinds: restrict the particle sums to these kinds
    (contacts of such a particle with any partner count); None = all particles."""
    return state_of(sim, sim.observe(kinds))


def state_of(sim, a: np.ndarray) -> RelaxState:
    """The RelaxState of a reduced observation vector `a` (kernels/relax.py columns)."""
    from ..kernels import relax as kr

    n = int(a[kr.N_SELECTED])
    total_c = a[kr.N_CONTACTS]
    if total_c > 0:
        mean_fc = a[kr.CONTACT_FORCE] / total_c
        num = a[kr.NET_FORCE_TOUCHING] / a[kr.N_TOUCHING] if a[kr.N_TOUCHING] > 0 else 0.0
        num_all = a[kr.NET_FORCE_FREE] / a[kr.N_FREE] if a[kr.N_FREE] > 0 else 0.0
        ratio = float(num / mean_fc) if mean_fc > 0 else 0.0
        ratio_all = float(num_all / mean_fc) if mean_fc > 0 else 0.0
        mean_u = float(a[kr.OVERLAP_SUM] / total_c)
    else:
        ratio = ratio_all = mean_u = 0.0
    ke = float(a[kr.KINETIC])
    return RelaxState(
        step=int(sim.step_count),
        force_ratio=ratio,
        force_ratio_all=ratio_all,
        kinetic_energy=ke,
        kinetic_per_particle=ke / max(n, 1),
        strain_energy=float(a[kr.STRAIN]),
        mean_overlap=mean_u,
        max_overlap=float(a[kr.OVERLAP_MAX]),
        contacts_per_particle=float(total_c / max(n, 1)),
        n=n,
    )


def use_mode(sim, mode: str, zero_velocities: bool = True) -> None:
    """Install the integrator of a relaxation mode on `sim` (kept until replaced). Only the
    relaxation integrators (DampedLeapfrog, QuickMin, Descent) are replaced; with another one
    (e.g. Brownian) "damped" keeps it and the other modes raise. A newly installed quickmin /
    descent integrator zeroes the velocities unless zero_velocities is False (resuming a run
    that had it installed)."""
    cls = mode_integrator(mode)
    cur = sim.integrator
    if type(cur) not in MODES.values():
        if cls is DampedLeapfrog:
            return
        raise InputError(f"{mode} relaxation would replace the simulation's own integrator")
    if type(cur) is cls:
        return
    sim.integrator = cls()
    if cls is not DampedLeapfrog and zero_velocities:
        sim.zero_velocities()


@dataclass(frozen=True)
class RelaxResult:
    """What one relaxation did: steps taken, why it stopped, and the last observation."""

    steps: int
    reason: str  # "balanced", "free", "steps" or "cap"
    state: RelaxState

    @property
    def converged(self) -> bool:
        return self.reason != "cap"

    @property
    def hit_cap(self) -> bool:
        return self.reason == "cap"

    def to_dict(self) -> dict:
        return {"steps": self.steps, "reason": self.reason, **self.state.to_dict()}


class Relax:
    """Relax a Simulation until a documented stop rule holds (see the module docstring).

    Parameters
    ----------
    mode : "quickmin" (default), "descent" (velocities zeroed after every step) or "damped"
        (the engine's local damping only).
    force_ratio : tolerance of the ``balanced`` rule (None disables it).
    overlap : tolerance of the largest overlap / length in the ``free`` rule (None disables
        it); ``use_mean_overlap`` tests the mean overlap of the force-carrying contacts.
    kinetic : kinetic-energy tolerance of the ``free`` rule, as an equivalent overlap / length.
    length : length unit of the tolerances [m] (default: largest radius of the measured kinds).
    stiffness : k_ref [N/m] of the kinetic rule (default: largest kn of the measured kinds).
    steps : run exactly this many steps (fixed relaxation, no criterion); overrides the rules.
    max_steps : step cap (reported as reason "cap" when hit).
    min_steps : no rule is tested before this many steps.
    check_every : steps between two observations (each is one on-device reduction + a copy
        of NCOL numbers).
    kinds : particle kinds the observations sum over (None = all).
    """

    def __init__(
        self,
        *,
        mode: str = "quickmin",
        force_ratio: float | None = 1e-2,
        overlap: float | None = 1e-4,
        kinetic: float = 1e-4,
        use_mean_overlap: bool = False,
        length: float | None = None,
        stiffness: float | None = None,
        steps: int | None = None,
        max_steps: int = 50_000,
        min_steps: int = 0,
        check_every: int = 128,
        kinds=None,
    ):
        mode_integrator(mode)
        for name, val in (("force_ratio", force_ratio), ("overlap", overlap)):
            if val is not None and not (isinstance(val, int | float) and val > 0 and math.isfinite(val)):
                raise InputError(f"relax {name} tolerance must be finite and > 0 (or None), got {val}")
        if not (isinstance(kinetic, int | float) and kinetic > 0 and math.isfinite(kinetic)):
            raise InputError(f"relax kinetic tolerance must be finite and > 0, got {kinetic}")
        for name, val in (("length", length), ("stiffness", stiffness)):
            if val is not None and not (val > 0 and math.isfinite(val)):
                raise InputError(f"relax {name} must be finite and > 0, got {val}")
        if steps is not None and (not isinstance(steps, int) or steps < 0):
            raise InputError(f"relax steps must be an integer >= 0, got {steps}")
        if not (int(max_steps) >= 1 and int(min_steps) >= 0 and int(check_every) >= 1):
            raise InputError("relax needs max_steps >= 1, min_steps >= 0 and check_every >= 1")
        if steps is None and force_ratio is None and overlap is None:
            raise InputError("relax needs a stop rule: force_ratio, overlap or a fixed number of steps")
        self.mode = mode
        self.force_ratio = force_ratio
        self.overlap = overlap
        self.kinetic = float(kinetic)
        self.use_mean_overlap = bool(use_mean_overlap)
        self.length = length
        self.stiffness = stiffness
        self.steps = None if steps is None else int(steps)
        self.max_steps = int(max_steps)
        self.min_steps = int(min_steps)
        self.check_every = int(check_every)
        self.kinds = None if kinds is None else tuple(int(k) for k in kinds)
        self.events = EventBus("relax")

    def subscribe(self, recorder) -> None:
        """Add a recorder (events.Recorder or a callable taking an Event)."""
        self.events.subscribe(recorder)

    def to_dict(self) -> dict:
        return {
            "mode": self.mode,
            "force_ratio": self.force_ratio,
            "overlap": self.overlap,
            "kinetic": self.kinetic,
            "use_mean_overlap": self.use_mean_overlap,
            "length": self.length,
            "stiffness": self.stiffness,
            "steps": self.steps,
            "max_steps": self.max_steps,
            "min_steps": self.min_steps,
            "check_every": self.check_every,
            "kinds": None if self.kinds is None else list(self.kinds),
        }

    @classmethod
    def from_dict(cls, d: dict | None) -> Relax:
        d = dict(d or {})
        known = set(cls().to_dict())
        bad = sorted(set(d) - known)
        if bad:
            raise InputError(f"unknown relax option(s): {', '.join(bad)} (known: {', '.join(sorted(known))})")
        return cls(**d)

    def replace(self, **kw) -> Relax:
        d = self.to_dict()
        d.update(kw)
        return Relax.from_dict(d)

    # ------------------------------------------------------------------ scales
    def _scales(self, sim) -> tuple[float, float]:
        kinds = sim.kinds
        sel = np.ones(sim.n, dtype=bool) if self.kinds is None else np.isin(kinds, self.kinds)
        if not np.any(sel):
            sel = np.ones(sim.n, dtype=bool)
        length = self.length if self.length is not None else float(sim.radii[sel].max())
        kn = sim.state.public(sim.state.per_particle("kn"))  # id order, as sel
        k = self.stiffness if self.stiffness is not None else float(kn[sel].max())
        return length, k

    def rule(self, s: RelaxState, length: float, k: float) -> str | None:
        """The rule that holds for observation `s`, or None."""
        _, u_at, ke_at, _ = self._tolerances(length, k)  # the numbers relax_rule gets
        if self.force_ratio is not None and s.contacts_per_particle > 0 and s.force_ratio <= self.force_ratio:
            return "balanced"
        if self.overlap is not None:
            u = s.mean_overlap if self.use_mean_overlap else s.max_overlap
            if u <= u_at and s.kinetic_per_particle <= ke_at:
                return "free"
        return None

    # ------------------------------------------------------------------ run
    def run(self, sim, callback=None) -> RelaxResult:
        """Relax `sim` in place; returns a RelaxResult (reason "cap" when max_steps was hit).
        callback(state) is called after every check (host side, between graph replays), as
        are the subscribed recorders (a chunk event each; module docstring).

        The mode's integrator is installed on `sim` and left there (so that consecutive
        relaxations replay the same captured graphs); `restore(sim)` puts the damped leapfrog
        back.
        """
        use_mode(sim, self.mode)
        start = sim.step_count
        self._emit("start", sim, message=self._describe())
        res = self._fixed(sim, start) if self.steps is not None else self._until_rule(sim, start, callback)
        self._emit("end", sim, message=f"{res.reason} after {res.steps} steps", data={"result": res})
        return res

    def _fixed(self, sim, start: int) -> RelaxResult:
        if not self.events.recorders:
            sim.run(self.steps)
            return RelaxResult(self.steps, "steps", measure(sim, self.kinds))
        check = 0
        while sim.step_count - start < self.steps or check == 0:
            sim.run(min(self.check_every, self.steps - (sim.step_count - start)))
            s = measure(sim, self.kinds)
            self._check_event(sim, check, s)
            check += 1
        return RelaxResult(self.steps, "steps", s)

    def _until_rule(self, sim, start: int, callback) -> RelaxResult:
        length, k = self._scales(sim)
        # at least one step first: contacts enter the history table at a force evaluation
        sim.run(min(max(self.min_steps, 1), self.max_steps))
        done = sim.step_count - start
        check = 0
        last = None  # the observation a device loop ended on (the state has not moved since)
        while True:
            s = measure(sim, self.kinds) if last is None else state_of(sim, last)
            last = None
            if callback is not None:
                callback(s)
            self._check_event(sim, check, s)
            check += 1
            why = self.rule(s, length, k)
            if why is not None:
                return RelaxResult(done, why, s)
            if done >= self.max_steps:
                return RelaxResult(done, "cap", s)
            full = (self.max_steps - done) // self.check_every
            if full >= 1 and callback is None and self._on_device(sim):
                decide, key = self._decide(sim, length, k), self._key(length, k)
                check += sim.run_until(self.check_every, full, decide, key) - 1
                last = sim.probe.read()
            else:
                sim.run(min(self.check_every, self.max_steps - done))
            done = sim.step_count - start

    # ------------------------------------------------------------------ device loops
    def _on_device(self, sim) -> bool:
        """Whether the checks run inside a device loop (Simulation.device_loops, no recorder:
        they need every observation on the host)."""
        from ..engine.loops import loop_ok

        on = bool(getattr(sim, "device_loops", False)) and not self.events.recorders
        return on and loop_ok(sim, self.check_every)

    def _tolerances(self, length: float, k: float) -> tuple[float, float, float, int]:
        """The rule's numbers as kernels/relax.py relax_rule takes them (-1: rule off)."""
        fr = -1.0 if self.force_ratio is None else float(self.force_ratio)
        u_at = -1.0 if self.overlap is None else self.overlap * length
        ke_at = 0.5 * k * (self.kinetic * length) ** 2
        return fr, u_at, ke_at, int(self.use_mean_overlap)

    def _key(self, length: float, k: float) -> tuple:
        return ("relax", self.kinds, *self._tolerances(length, k))

    def _decide(self, sim, length: float, k: float):
        """decide(ctx, loop) of a device loop: the observation, then the stop rule on it."""
        from ..kernels import relax as kr

        probe, tol = sim.probe, self._tolerances(length, k)

        def decide(ctx, loop):
            probe.launch(ctx, self.kinds)
            wp.launch(kr.relax_rule, 1, inputs=[probe.result, *tol], outputs=[loop], device=ctx.device)

        return decide

    # ------------------------------------------------------------------ events
    def _emit(self, kind: str, sim, **fields) -> None:
        if self.events.recorders:
            self.events.emit(
                kind, stage="relax", sim=sim, step=int(sim.step_count), time=float(sim.time), **fields
            )

    def _check_event(self, sim, check: int, s: RelaxState) -> None:
        values = {k: v for k, v in s.to_dict().items() if k not in ("step", "n")}
        self._emit("chunk", sim, index=check, values=values)

    def _describe(self) -> str:
        if self.steps is not None:
            return f"{self.mode}, {self.steps} steps"
        rules = [f"force_ratio <= {self.force_ratio:g}"] if self.force_ratio is not None else []
        if self.overlap is not None:
            rules.append(f"overlap <= {self.overlap:g} length")
        return f"{self.mode} until {' or '.join(rules)} (at most {self.max_steps} steps)"


def restore(sim) -> None:
    """Put the damped leapfrog back after a quickmin / descent relaxation."""
    if type(sim.integrator) in (QuickMin, Descent):
        sim.integrator = DampedLeapfrog()
