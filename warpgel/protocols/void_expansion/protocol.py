"""`VoidExpansion`: the VEM stages on the protocol skeleton (package docstring: the stages)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ... import placement
from ...box import Box
from ...structure import STRUCTURE, VOID, Structure
from ..base import Protocol, RunState, series_field, stack_field, transient
from ..relax import RelaxResult, measure
from . import relaxation
from .final import final_structure
from .params import VEMParams, geometry
from .result import VoidExpansionResult, inflection_results, run_results, snapshots
from .stop_rule import Stage3Rule

SERIES = (
    "q",
    "z",
    "strain_energy",
    "phi_total",
    "relax_steps",
    "relax_capped",
    "force_ratio",
    "kinetic_energy",
    "mean_overlap",
    "max_overlap",
    "contacts_per_particle",
    "step",
)


@dataclass
class GrowthState(RunState):
    """The growth stage (what a checkpoint holds besides the engine state)."""

    series: dict = series_field()  # SERIES key -> list, one entry per recorded cycle
    positions: list = stack_field()  # snapshot k: positions before growth k + 1
    relax_log: list = None
    q_est: dict | None = None  # the stop rule's last estimate
    stopped_by: str = "q_max"
    radii: np.ndarray = transient()  # current radii of all particles [m]
    kind: np.ndarray = transient()

    def __post_init__(self):
        self.relax_log = [] if self.relax_log is None else self.relax_log
        self.series = self.series or {k: [] for k in SERIES}


class VoidExpansion(Protocol):
    """Void expansion method with the thesis defaults (Table 6.1 / 7.1); all SI.

    Parameters (keywords or a VEMParams; docs/parameters.md lists them with units, symbols
    and flags): ns, phi, nv or n, r_s, r_v0, blowup_steps (m), kn_s, ks_s, kn_v, ks_v,
    rho_s, rho_v, damping (alpha), friction (mu), eps, z_target (z*); relax, relax_blowup,
    relax_final: Relax objects or option tables merged into the stage defaults
    (relaxation.py), relax="thesis" selects the thesis rule (presets/vem_thesis.toml);
    void_mass_floor, safety, skin, phi_total_max / q_max, stage3_dphi,
    min_cycles_after_inflection, snapshot_every, capacity, contacts, device, seed, graph,
    timestep ("fixed" | "per_cycle"), spatial_order; checkpoint, checkpoint_every (growth
    cycles): resumable checkpoints, `VoidExpansion.resume(path)` continues bit-identically
    on the same device type, run(wall_limit_s=) pauses (RunPaused) after the cycle that
    passes the limit.

    Inertia: during the blow-up the structure particles already carry their final mass, and
    a void's mass is floored at void_mass_floor m_S kn_V / kn_S so that the time step is set
    by the structure particles (docs/vem.md)."""

    name = "vem"
    title = "void expansion"
    Params = VEMParams
    State = GrowthState
    cycle_name = "growth cycle"

    def __init__(self, params=None, /, **kw):
        super().__init__(params, **kw)
        c = self.config
        geo = geometry(c)
        self.ns, self.phi, self.nv, self.n = c.ns, c.phi, geo.nv, geo.n
        self.r_s, self.r_v0, self.m, self.rho_v = c.r_s, geo.r_v0, c.blowup_steps, geo.rho_v
        self.skin, self.q_max, self.L = geo.skin, geo.q_max, geo.L
        self.capacity, self.contacts = geo.capacity, geo.contacts
        dq = self.r_v0 / self.r_s
        self.relax = relaxation.growth(c.relax, dq)
        relaxation.warn_if_uncalibrated(c.relax, c.kn_v / c.kn_s)
        self.relax_blowup = relaxation.stage(c.relax_blowup, relaxation.DEFAULT_BLOWUP_RELAX)
        self.relax_final = relaxation.stage(c.relax_final, relaxation.DEFAULT_FINAL_RELAX)
        from ...ordering import wants_order

        self.spatial_order = wants_order(c.spatial_order, self.ns + self.nv)
        self.stop_rule = Stage3Rule(
            c.z_target, self.phi, self.n, c.stage3_dphi, c.min_cycles_after_inflection
        )

    # ------------------------------------------------------------------ parameters
    @property
    def mass_s(self) -> float:
        """Structure particle mass m_S [kg]."""
        return self.rho_s * 4.0 / 3.0 * math.pi * self.r_s**3

    def params(self) -> dict:
        """The run's parameters, resolved (provenance: /params of the result file)."""
        c = self.config
        keep = ("ns", "phi", "r_s", "blowup_steps", "kn_s", "ks_s", "kn_v", "ks_v", "rho_s", "damping")
        keep += ("friction", "eps", "z_target", "void_mass_floor", "safety", "phi_total_max")
        keep += ("stage3_dphi", "min_cycles_after_inflection", "snapshot_every", "seed", "timestep")
        p = {"protocol": "void_expansion", **{k: getattr(c, k) for k in keep}}
        p.update(nv=self.nv, n=self.n, r_v0=self.r_v0, rho_v=self.rho_v, skin=self.skin, q_max=self.q_max)
        p.update(
            capacity=self.capacity, contacts=self.contacts, box_edge=self.L, spatial_order=self.spatial_order
        )
        p.update(relax=self.relax.to_dict(), relax_blowup=self.relax_blowup.to_dict())
        p["relax_final"] = self.relax_final.to_dict()
        return p

    def provenance(self) -> dict:
        return self.params()

    def args(self) -> dict:
        """The parameters as given, JSON-normalised (what a checkpoint stores)."""
        return self.stored_params()

    def engine_options(self) -> dict:
        return {"graph": self.graph}

    def masses(self, radii: np.ndarray, kind: np.ndarray) -> np.ndarray:
        """Inertial masses [kg]: structure particles at their final mass m_S, voids
        max(rho_V 4/3 pi r^3, void_mass_floor m_S kn_V / kn_S)."""
        m = np.full(radii.shape, self.mass_s)
        v = kind == VOID
        m[v] = np.maximum(self.rho_v * 4.0 / 3.0 * math.pi * radii[v] ** 3, self.void_floor)
        return m

    @property
    def void_floor(self) -> float:
        """The void mass floor [kg]: void_mass_floor m_S kn_V / kn_S."""
        return self.void_mass_floor * self.mass_s * self.kn_v / self.kn_s

    # ------------------------------------------------------------------ setup
    def initial_structure(self) -> Structure:
        """Random placement (Step 1): structure particles at r_s / (m + 1), voids at r_v0."""
        n = self.ns + self.nv
        box = Box.cube(self.L)
        x = placement.uniform(n, self.L, self.seed)
        if self.spatial_order:
            x = placement.morton_blocks(x, box, 2.0 * self.r_s, [slice(0, self.ns), slice(self.ns, n)])
        r = np.empty(n)
        r[: self.ns] = self.r_s / (self.m + 1)
        r[self.ns :] = self.r_v0
        kind = np.full(n, VOID, dtype=np.int8)
        kind[: self.ns] = STRUCTURE
        return Structure(x, r, box, kind)

    def make_simulation(self, structure: Structure | None = None):
        from ...engine import ContactModel, Simulation

        s = self.initial_structure() if structure is None else structure
        model = ContactModel(
            kn={STRUCTURE: self.kn_s, VOID: self.kn_v},
            ks={STRUCTURE: self.ks_s, VOID: self.ks_v},
            density={STRUCTURE: self.rho_s, VOID: self.rho_v},
            friction=self.friction,
            damping=self.damping,
        )
        sim = Simulation(
            s,
            model,
            device=self.device,
            skin=self.skin,
            capacity=self.capacity,
            contacts=self.contacts,
            seed=self.seed,
            graph=self.graph,
        )
        sim.set_masses(self.masses(s.radii, s.kind))
        sim.dt = self.safety * sim.critical_dt()
        # cells for the blown-up radius r_S from the start: the blow-up (radii growing to r_S)
        # then remakes no cell list, each remake dropping the captured CUDA graphs (13 per
        # N_V = 4000 run before); rows, hence results, do not depend on the cells
        sim.neighbors.ensure_grid(None, sim.state.x, rmax=max(self.r_s, float(s.radii.max())))
        return sim

    def _grow(self, g: GrowthState) -> None:
        """New radii (and masses; they only grow: the old step stays safe); under timestep =
        "per_cycle" a new time step from them. Void growth runs on the device (grow_radii:
        the radii, masses and inertias of `masses()` to the bit, no host round trip); the
        blow-up changes the structure radii at a fixed mass and goes through set_radii."""
        void = g.kind == VOID
        if g.stage == "growth" and np.any(void):
            r_v = float(g.radii[void][0])
            g.sim.grow_radii(VOID, r_v, density=self.rho_v, mass_floor=self.void_floor)
        else:
            g.sim.set_radii(g.radii, masses=self.masses(g.radii, g.kind))
        if self.timestep == "per_cycle":
            g.sim.dt = self.safety * g.sim.critical_dt()

    # ------------------------------------------------------------------ skeleton steps
    def setup(self) -> GrowthState:
        sim = self.make_simulation()
        return GrowthState(sim=sim, radii=sim.radii, kind=sim.kinds, stage="blowup")

    def prepare(self, g: GrowthState) -> None:
        """Step 2: blow-up of the structure particles (chunk events), then snapshot 0."""
        is_s = g.kind == STRUCTURE
        r0 = self.r_s / (self.m + 1)
        self.emit("stage", g, stage="blowup", message="structure blow-up")
        for b in range(1, self.m + 1):
            g.radii[is_s] = r0 * (b + 1) if b < self.m else self.r_s
            self._grow(g)
            res = self.relax_blowup.run(g.sim)
            g.relax_log.append({"stage": "blowup", "cycle": b, **res.to_dict()})
            self.emit("chunk", g, stage="blowup", index=b, values={"relax_steps": res.steps})
        g.radii[is_s] = self.r_s
        g.stage = "growth"
        self.emit("stage", g, stage="growth", message="void growth")
        self._record(g, None)  # cycle 0: after the blow-up, voids at r_v0
        self.emit_cycle(g)

    def advance(self, g: GrowthState) -> bool:
        """Step 3: grow every void by r_v0 and relax; Step 4: the stop rules."""
        g.cycle += 1
        g.radii[g.kind == VOID] = self.r_v0 * (g.cycle + 1)
        self._grow(g)
        res = self.relax.run(g.sim)
        g.relax_log.append({"stage": "growth", "cycle": g.cycle, **res.to_dict()})
        rec = self._record(g, res)
        if rec["q"] >= self.q_max - 1e-12:
            g.stopped_by = "q_max"
            return True
        g.q_est = self.stop_rule(g.series)
        if g.q_est is not None and g.q_est.get("stop"):
            g.stopped_by = "stage3"
            return True
        return False

    def restore(self, sim, g: GrowthState) -> GrowthState:
        from ..relax import use_mode

        use_mode(sim, self.relax.mode, zero_velocities=False)  # the hook the interrupted run had
        g.sim, g.radii, g.kind = sim, sim.radii, sim.kinds
        return g

    def describe(self, g: GrowthState) -> str:
        return f"q = {g.values['q']:.4f}" if g.values else ""

    def _record(self, g: GrowthState, res: RelaxResult | None) -> dict:
        """Append the state after a growth relaxation (or the blow-up) to the series and
        store the positions (snapshot g.cycle)."""
        from ...analysis import inflection as infl

        sim = g.sim
        st = res.state if res is not None else measure(sim)
        q = float(g.radii[g.kind == VOID][0] / self.r_s)
        rec = {
            "q": q,
            "z": sim.coordination(eps=self.eps, kinds=(STRUCTURE,)),
            "strain_energy": st.strain_energy,
            "phi_total": float(infl.phi_total(q, self.phi, self.n)),
            "relax_steps": res.steps if res is not None else 0,
            "relax_capped": int(res.hit_cap) if res is not None else 0,
            "force_ratio": st.force_ratio,
            "kinetic_energy": st.kinetic_energy,
            "mean_overlap": st.mean_overlap,
            "max_overlap": st.max_overlap,
            "contacts_per_particle": st.contacts_per_particle,
            "step": sim.step_count,
        }
        for k, v in rec.items():
            g.series[k].append(v)
        g.positions.append(sim.positions)
        g.values = rec
        return rec

    def finish(self, g: GrowthState) -> VoidExpansionResult:
        """Step 5 (inflection analysis) and Step 6 (final structure), and the result."""
        from ...device import describe

        growth_wall = self.elapsed(g)
        growth_steps = g.sim.step_count
        arrays = {k: np.asarray(v) for k, v in g.series.items()}
        results = inflection_results(self, arrays)
        k_star = int(np.argmin(np.abs(arrays["z"] - self.z_target)))
        self.emit("stage", g, stage="final", message="final structure")
        final, fin = final_structure(self, g.positions[k_star], self.relax_final, g.relax_log)
        results.update(fin)
        results.update(run_results(g, arrays, k_star, growth_steps, growth_wall, self.elapsed(g)))
        results.update(contacts_final_table=int(g.sim.n_slots), capacity_final_table=int(g.sim.capacity))
        return VoidExpansionResult(
            structure=final,
            series=arrays,
            results=results,
            params=self.params(),
            snapshots=snapshots(self, g.positions, arrays, g.kind, k_star),
            device=describe(g.sim.device),
            seed=self.seed,
            relax_log=g.relax_log,
        )

    def progress_bar(self, g: GrowthState):
        from ..progress import Bars

        total = self.m + int(math.ceil(self.q_max / (self.r_v0 / self.r_s)))
        start = self.m + g.cycle if g.cycle else 0

        def on(ev, bars):
            if ev.kind not in ("chunk", "cycle") or (ev.kind == "cycle" and ev.index == 0):
                return
            bar = bars.open("vem", total=total, initial=start, desc="vem", unit="cycle")
            bar.update(1)
            if ev.kind == "cycle":
                v = ev.values
                bar.set_postfix(q=f"{v['q']:.3f}", z=f"{v['z']:.2f}", steps=int(v["relax_steps"]))

        return Bars(on)
