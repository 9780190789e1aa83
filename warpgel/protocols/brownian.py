"""Brownian coagulation of a DLVO suspension into a particle gel (thesis sec. 3.1, 3.4).

Stages (``BrownianCoagulation.run``):

1. Stable suspension: random non-overlapping placement of N spheres at volume fraction phi in a
   periodic cube, equilibrated by Brownian dynamics under the purely repulsive double-layer
   potential (vdW off, no bonding) of the initial state: Psi = psi_initial (dpH path) or
   kappa = kappa_initial (dI path).
2. Destabilisation: the vdW attraction is switched on and the potential moves to its final
   state, either at once (step change, the thesis' structures) or along a time schedule:
   dpH path, Psi drops to psi0 at fixed kappa; dI path, kappa rises to `kappa` at fixed psi0.
   Pairs reaching the primary minimum bond irreversibly; pairs in the secondary minimum stay
   free to rearrange.
3. Coagulation runs until the largest cluster percolates along every periodic axis and at most
   `unbonded_tolerance` of the particles lie outside it, or until `max_time`.

The result is written with warpgel.io.hdf5.write (DESIGN.md layout): /structure (positions,
radii, kind, bonds, cluster_id), /series (time, bonded_fraction, bonds_per_particle,
coordination, largest_cluster, ...), /snapshots/suspension (the stable suspension),
/results (scalars), /params (every parameter).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from ..box import Box
from ..dlvo import DLVO
from ..errors import InputError
from ..structure import Structure

PATHS = ("dpH", "dI")


# ---------------------------------------------------------------------- placement and clusters
def random_suspension(
    n: int, phi: float, diameter: float, seed: int = 0, min_gap: float = 0.0, max_iter: int = 200000
) -> Structure:
    """N non-overlapping spheres at volume fraction phi in a periodic cube (centre gaps >= min_gap).

    Uniform random positions, then overlapping pairs are pushed apart along their centre line
    (half the overlap each, repeated on a Verlet list) until no pair is closer than
    diameter + min_gap. Deterministic for a given seed.
    """
    from scipy.spatial import cKDTree

    if not (0 < phi <= 0.55):
        raise InputError(f"volume fraction must be in (0, 0.55], got {phi}")
    if n < 2:
        raise InputError(f"need at least 2 particles, got {n}")
    rng = np.random.default_rng(seed)
    d = float(diameter)
    L = (n * math.pi * d**3 / (6.0 * phi)) ** (1.0 / 3.0)
    x = rng.uniform(0.0, L, (n, 3))
    dmin = d + float(min_gap)
    skin = 0.2 * d
    it = 0
    while it < max_iter:
        pairs = cKDTree(x, boxsize=L).query_pairs(dmin + skin, output_type="ndarray")
        x0 = x.copy()
        while it < max_iter:
            it += 1
            dv = x[pairs[:, 1]] - x[pairs[:, 0]]
            dv -= L * np.round(dv / L)
            dist = np.linalg.norm(dv, axis=1)
            ov = dist < dmin
            if not ov.any():
                if len(cKDTree(x, boxsize=L).query_pairs(dmin, output_type="ndarray")) == 0:
                    return Structure(x, 0.5 * d, Box.cube(L))
                break
            q, dv, dist = pairs[ov], dv[ov], dist[ov]
            push = (0.51 * (dmin - dist) + 1e-6 * d)[:, None] * dv / np.maximum(dist, 1e-12 * d)[:, None]
            np.add.at(x, q[:, 0], -push)
            np.add.at(x, q[:, 1], push)
            x %= L
            moved = x - x0
            moved -= L * np.round(moved / L)
            if np.max(np.einsum("ij,ij->i", moved, moved)) > (0.5 * skin) ** 2:
                break
    raise InputError(f"could not place {n} non-overlapping spheres at phi = {phi} within {max_iter} sweeps")


def clusters(n: int, bonds: np.ndarray, positions: np.ndarray | None = None, box: Box | None = None):
    """Connected clusters of the bond graph.

    Returns (labels (N,) int, sizes (n_clusters,) int, wraps (3,) bool): clusters are numbered by
    decreasing size (0 = largest); wraps tells along which periodic axes the largest cluster is
    connected to its own periodic image (percolation), computed from the bond winding numbers
    of its spanning tree when positions and box are given.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    b = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    g = coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(n, n)).tocsr()
    nc, lab = connected_components(g, directed=False)
    sizes = np.bincount(lab, minlength=nc)
    order = np.argsort(-sizes, kind="stable")
    rank = np.empty(nc, dtype=np.int64)
    rank[order] = np.arange(nc)
    labels = rank[lab]
    sizes = sizes[order]
    wraps = np.zeros(3, dtype=bool)
    if positions is None or box is None or len(b) == 0 or sizes[0] < 2:
        return labels, sizes, wraps
    x = np.asarray(positions, dtype=np.float64)
    root = int(np.flatnonzero(labels == 0)[0])
    nodes, pred = breadth_first_order(g + g.T, root, directed=False, return_predecessors=True)
    u = x.copy()
    for k in nodes[1:]:
        p = pred[k]
        u[k] = u[p] + box.minimum_image(x[k] - x[p])
    inc = b[(labels[b[:, 0]] == 0)]
    if len(inc):
        dv = box.minimum_image(x[inc[:, 1]] - x[inc[:, 0]])
        wind = np.round((u[inc[:, 1]] - u[inc[:, 0]] - dv) / box.L)
        wraps = np.any(wind != 0, axis=0) & np.array(box.periodic)
    return labels, sizes, wraps


def interpenetration(gaps: np.ndarray, diameter: float) -> dict:
    """Bond interpenetration statistics (thesis sec. 5.2): fraction of bonds above 1% d0, max."""
    pen = np.maximum(-np.asarray(gaps), 0.0) / diameter
    if pen.size == 0:
        return {"interpenetration_max_d0": 0.0, "interpenetration_mean_d0": 0.0, "fraction_above_1pct": 0.0}
    return {
        "interpenetration_max_d0": float(pen.max()),
        "interpenetration_mean_d0": float(pen.mean()),
        "fraction_above_1pct": float(np.mean(pen > 0.01)),
    }


# ---------------------------------------------------------------------- protocol
@dataclass
class CoagulationResult:
    structure: Structure
    cluster_id: np.ndarray
    series: dict
    results: dict
    params: dict
    suspension: np.ndarray
    device: str
    seed: int

    def write(self, path):
        from ..io import hdf5

        return hdf5.write(
            path,
            self.structure,
            params=self.params,
            series=self.series,
            results=self.results,
            snapshots={"suspension": {"positions": self.suspension, "radii": self.structure.radii}},
            extra={"structure": {"cluster_id": self.cluster_id.astype(np.int32)}},
            device=self.device,
            seed=self.seed,
        )


@dataclass
class BrownianCoagulation:
    """Brownian coagulation protocol (SI units; see module docstring for the stages).

    psi0 [V] final surface potential; kappa [1/m] final inverse Debye length; path "dpH"
    (Psi: psi_initial -> psi0 at fixed kappa) or "dI" (kappa: kappa_initial -> kappa at fixed
    psi0). ramp_time [s]: 0 = step change, else a linear ramp over that time; schedule: an
    explicit piecewise-linear [(t [s], value), ...] of Psi [V] (dpH) or kappa [1/m] (dI) from
    the start of the destabilisation (overrides ramp_time). dt: None = the largest time step
    that resolves every potential of the run (warpgel.brownian.time_step); a given dt is
    checked. max_time caps the destabilisation stage [s]; check_interval [s] sets how often
    clusters are analysed and series recorded.
    """

    n: int = 8000
    phi: float = 0.4
    psi0: float = 15e-3
    kappa: float = 1e8
    path: str = "dpH"
    psi_initial: float = 30e-3
    kappa_initial: float | None = None
    ramp_time: float = 0.0
    schedule: list | None = None
    hamaker: float = 4.76e-20
    diameter: float = 0.5e-6
    epsilon_r: float = 81.0
    temperature: float = 293.0
    valency: int = 1
    viscosity: float = 1e-3
    min_gap: float | None = None
    equilibration_time: float = 2e-3
    max_time: float = 2.0
    max_steps: int | None = None
    check_interval: float = 2e-3
    unbonded_tolerance: float = 1e-3
    resolution: float = 0.1
    dt: float | None = None
    bond_stiffness_factor: float = 1.0 / 16.0
    bond_shear_stiffness: float = 0.0
    skin: float | None = None
    capacity: int = 64
    contacts: int = 20
    coordination_tolerance: float = 0.01
    seed: int = 0
    device: str = "auto"
    extra: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ validation
    @classmethod
    def from_dict(cls, d: dict) -> BrownianCoagulation:
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise InputError(f"unknown Brownian coagulation parameter(s): {', '.join(unknown)}")
        return cls(**d)

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("extra", None)
        return d

    def validate(self) -> None:
        if not (isinstance(self.n, int | np.integer) and self.n >= 2):
            raise InputError(f"number of particles must be an integer >= 2, got {self.n}")
        if not (0 < self.phi <= 0.55):
            raise InputError(f"volume fraction phi must be in (0, 0.55], got {self.phi}")
        if self.path not in PATHS:
            raise InputError(f"destabilisation path must be one of {PATHS}, got {self.path!r}")
        for name in ("psi0", "psi_initial"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"{name} (surface potential) must be finite and >= 0 V, got {v}")
        for name in (
            "kappa",
            "temperature",
            "viscosity",
            "diameter",
            "epsilon_r",
            "max_time",
            "check_interval",
        ):
            v = getattr(self, name)
            if not (v is not None and math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be finite and > 0, got {v}")
        if self.kappa_initial is not None and not (
            math.isfinite(self.kappa_initial) and self.kappa_initial > 0
        ):
            raise InputError(f"kappa_initial must be finite and > 0, got {self.kappa_initial}")
        if not (self.hamaker >= 0 and math.isfinite(self.hamaker)):
            raise InputError(f"Hamaker constant must be finite and >= 0 J, got {self.hamaker}")
        if not (self.equilibration_time >= 0 and self.ramp_time >= 0):
            raise InputError("equilibration_time and ramp_time must be >= 0 s")
        if not (0 <= self.unbonded_tolerance < 1):
            raise InputError(f"unbonded_tolerance must be in [0, 1), got {self.unbonded_tolerance}")
        if not (0 < self.bond_stiffness_factor <= 0.25):
            raise InputError(
                f"bond_stiffness_factor (K dt / gamma) must be in (0, 0.25], got {self.bond_stiffness_factor}"
            )
        if self.path == "dpH" and self.psi_initial <= self.psi0 and self.schedule is None:
            raise InputError(f"dpH path: psi_initial ({self.psi_initial}) must exceed psi0 ({self.psi0})")
        if self.path == "dI":
            if self.psi0 <= 0:
                raise InputError(
                    "dI path needs a surface potential psi0 > 0 (at 0 V there is no double layer)"
                )
            if self.kappa_initial is not None and self.kappa_initial >= self.kappa and self.schedule is None:
                raise InputError(
                    f"dI path: kappa_initial ({self.kappa_initial}) must be below kappa ({self.kappa})"
                )

    # ------------------------------------------------------------------ potentials
    def _model(self, **kw) -> DLVO:
        base = dict(
            hamaker=self.hamaker,
            diameter=self.diameter,
            epsilon_r=self.epsilon_r,
            temperature=self.temperature,
            valency=self.valency,
            kappa=self.kappa,
            surface_potential=self.psi0,
            min_gap=self.min_gap,
        )
        base.update(kw)
        return DLVO(**base)

    def _kappa0(self) -> float:
        return self.kappa / 3.0 if self.kappa_initial is None else self.kappa_initial

    def schedule_points(self) -> list[tuple[float, float]]:
        """Piecewise-linear schedule [(t, value)] of Psi [V] (dpH) or kappa [1/m] (dI)."""
        if self.schedule is not None:
            pts = [(float(t), float(v)) for t, v in self.schedule]
            if not pts or any(b[0] < a[0] for a, b in zip(pts, pts[1:], strict=False)) or pts[0][0] < 0:
                raise InputError("schedule must be a non-empty list of (t, value) with non-decreasing t >= 0")
            for _, v in pts:
                if not (math.isfinite(v) and (v >= 0 if self.path == "dpH" else v > 0)):
                    raise InputError(
                        f"schedule value {v} is not a valid {'Psi' if self.path == 'dpH' else 'kappa'}"
                    )
            return pts
        final = self.psi0 if self.path == "dpH" else self.kappa
        start = self.psi_initial if self.path == "dpH" else self._kappa0()
        if self.ramp_time > 0:
            return [(0.0, start), (self.ramp_time, final)]
        return [(0.0, final)]

    def value_at(self, t: float) -> float:
        pts = self.schedule_points()
        ts = np.array([p[0] for p in pts])
        vs = np.array([p[1] for p in pts])
        return float(np.interp(t, ts, vs)) if len(pts) > 1 else float(vs[0])

    def model_at(self, t: float) -> DLVO:
        """The DLVO potential at time t [s] after the start of the destabilisation."""
        v = self.value_at(t)
        return self._model(surface_potential=v) if self.path == "dpH" else self._model(kappa=v)

    def suspension_model(self) -> DLVO:
        """Stage-1 potential: the initial double layer alone (vdW off): purely repulsive."""
        if self.path == "dpH":
            psi = self.schedule_points()[0][1] if self.schedule is not None else self.psi_initial
            return self._model(hamaker=0.0, surface_potential=psi)
        kap = self.schedule_points()[0][1] if self.schedule is not None else self._kappa0()
        return self._model(hamaker=0.0, kappa=kap)

    def stage_models(self) -> list[DLVO]:
        """Potentials visited by the destabilisation (schedule nodes and 16 points per segment)."""
        pts = self.schedule_points()
        ts = [pts[0][0]]
        for a, b in zip(pts, pts[1:], strict=False):
            ts += list(np.linspace(a[0], b[0], 17)[1:])
        return [self.model_at(t) for t in ts]

    def plan(self) -> dict:
        """Time steps, potentials and cutoffs of the run, without running (validates everything)."""
        from .. import brownian as bd

        self.validate()
        a = 0.5 * self.diameter
        sus = self.suspension_model()
        models = self.stage_models()
        ts1 = bd.time_step(sus, a, viscosity=self.viscosity, bonding=False, resolution=self.resolution)
        ts2 = bd.time_step(
            models,
            a,
            viscosity=self.viscosity,
            bonding=self.hamaker > 0,
            resolution=self.resolution,
            dt=self.dt,
        )
        dt1 = min(ts1.dt, ts2.dt)
        r_cut = max([m.cutoff() for m in models] + [sus.cutoff()])
        final = models[-1]
        return {
            "dt_suspension": dt1,
            "dt": ts2.dt,
            "time_step": ts2.to_dict(),
            "time_step_suspension": ts1.to_dict(),
            "r_cut": r_cut,
            "final_potential": final.summary(),
            "suspension_potential": sus.summary(),
            "bond_stiffness": bd.bond_stiffness(ts2.dt, a, self.viscosity, self.bond_stiffness_factor),
            "equilibration_steps": int(math.ceil(self.equilibration_time / dt1)),
            "max_steps": int(math.ceil(self.max_time / ts2.dt))
            if self.max_steps is None
            else int(self.max_steps),
            "describe": ts2.describe(),
        }

    # ------------------------------------------------------------------ run
    def build(self, structure: Structure | None = None):
        """Create (simulation, force, integrator, plan) for a structure (default: placement)."""
        from .. import brownian as bd

        plan = self.plan()
        s = (
            structure
            if structure is not None
            else random_suspension(self.n, self.phi, self.diameter, self.seed)
        )
        k = plan["bond_stiffness"]
        sim = bd.simulation(
            s,
            dt=max(plan["dt"], plan["dt_suspension"]),
            bond_k=k,
            bond_shear_k=self.bond_shear_stiffness,
            reach=plan["r_cut"] - self.diameter,
            skin=0.1 * self.diameter if self.skin is None else self.skin,
            capacity=self.capacity,
            contacts=self.contacts,
            device=self.device,
            seed=self.seed,
        )
        sim.dt = plan["dt_suspension"]
        force = bd.DLVOForce(sim, self.suspension_model(), r_cut=plan["r_cut"], bonding=False)
        sim.add_force(force)
        integ = bd.BrownianIntegrator(
            sim, temperature=self.temperature, viscosity=self.viscosity, seed=self.seed
        )
        sim.integrator = integ
        return sim, force, integ, plan

    def run(self, *, progress: bool = False, structure: Structure | None = None) -> CoagulationResult:
        from .. import brownian as bd
        from .. import device as _device

        wall0 = _time.perf_counter()
        sim, force, integ, plan = self.build(structure)
        d = self.diameter
        # ---- stage 1: stable suspension
        n_eq = plan["equilibration_steps"]
        bar = _bar(progress, n_eq, "suspension")
        done = 0
        while done < n_eq:
            k = min(4096, n_eq - done)
            sim.run(k)
            done += k
            if bar is not None:
                bar.update(k)
        if bar is not None:
            bar.close()
        suspension = sim.positions
        wall_eq = _time.perf_counter() - wall0
        # ---- stage 2: destabilisation and coagulation
        sim.dt = plan["dt"]
        dt = sim.dt
        t0_steps = sim.step_count
        varying = len(self.schedule_points()) > 1
        update_every = 64
        check_every = max(update_every, int(round(self.check_interval / dt / update_every)) * update_every)
        max_steps = plan["max_steps"]
        force.set(self.model_at(0.0), bonding=self.hamaker > 0)
        series = {
            k: []
            for k in (
                "time",
                "step",
                "bonded_fraction",
                "bonds_per_particle",
                "coordination",
                "largest_cluster",
                "n_clusters",
                "percolating",
                "surface_potential",
                "kappa",
            )
        }

        def record(t):
            bonds = sim.bonds()
            lab, sizes, wraps = clusters(sim.n, bonds, sim.positions, sim.box)
            deg = np.bincount(bonds.ravel(), minlength=sim.n)
            m = force.model
            series["time"].append(t)
            series["step"].append(sim.step_count - t0_steps)
            series["bonded_fraction"].append(float(np.mean(deg > 0)))
            series["bonds_per_particle"].append(2.0 * len(bonds) / sim.n)
            series["coordination"].append(sim.coordination(self.coordination_tolerance))
            series["largest_cluster"].append(int(sizes[0]))
            series["n_clusters"].append(int(len(sizes)))
            perc = bool(np.all(wraps[np.array(sim.box.periodic)]))
            series["percolating"].append(int(perc))
            series["surface_potential"].append(m.surface_potential)
            series["kappa"].append(m.kappa)
            outside = (sim.n - int(sizes[0])) / sim.n
            return perc and outside <= self.unbonded_tolerance, lab, sizes, wraps

        converged, lab, sizes, wraps = record(0.0)
        bar = _bar(progress, max_steps, f"coagulation psi0={self.psi0 * 1e3:g} mV")
        steps = 0
        wall_c0 = _time.perf_counter()
        while not converged and steps < max_steps:
            k_check = min(check_every, max_steps - steps)
            left = k_check
            while left > 0:
                k = min(update_every, left) if varying else left
                if varying:
                    force.set(self.model_at(steps * dt))
                sim.run(k)
                steps += k
                left -= k
            if bar is not None:
                bar.update(k_check)
                bar.set_postfix(
                    largest=f"{series['largest_cluster'][-1] / sim.n:.4f}",
                    z=f"{series['bonds_per_particle'][-1]:.2f}",
                    refresh=False,
                )
            converged, lab, sizes, wraps = record(steps * dt)
        if bar is not None:
            bar.close()
        wall_c = _time.perf_counter() - wall_c0
        bonds = sim.bonds()
        gaps = bd.bond_gaps(sim)
        final = self.model_at(steps * dt)
        ext = final.extrema()
        results = {
            "converged": int(converged),
            "coagulation_time": steps * dt,
            "coagulation_steps": steps,
            "equilibration_steps": n_eq,
            "dt": dt,
            "dt_suspension": plan["dt_suspension"],
            "bond_stiffness": plan["bond_stiffness"],
            "n_bonds": len(bonds),
            "bonds_per_particle": 2.0 * len(bonds) / sim.n,
            "z": sim.coordination(self.coordination_tolerance),
            "largest_cluster_fraction": float(sizes[0]) / sim.n,
            "percolating": int(series["percolating"][-1]),
            "wraps": wraps.astype(np.int8),
            "unbonded_fraction": float(np.mean(np.bincount(bonds.ravel(), minlength=sim.n) == 0)),
            "n_clusters": int(len(sizes)),
            "barrier_kT": ext.barrier,
            "secondary_minimum_d0": ext.r_sec / d if ext.exists else math.nan,
            "secondary_minimum_kT": ext.v_sec if ext.exists else math.nan,
            "wall_time": _time.perf_counter() - wall0,
            "wall_time_equilibration": wall_eq,
            "wall_time_coagulation": wall_c,
            "steps_per_second": steps / wall_c if wall_c > 0 else math.nan,
            "phi": float(sim.structure().volume_fraction),
            "rebuilds": int(sim.diagnostics.rebuilds),
        }
        results.update(interpenetration(gaps, d))
        params = self.to_dict()
        params.update(
            {
                "plan": plan,
                "engine": sim.info(),
                "integrator": integ.to_dict(),
                "final_potential": final.to_dict(),
                "suspension_potential": self.suspension_model().to_dict(),
            }
        )
        ser = {k: np.asarray(v) for k, v in series.items()}
        return CoagulationResult(
            structure=sim.structure(),
            cluster_id=lab,
            series=ser,
            results=results,
            params=params,
            suspension=suspension,
            device=_device.describe(sim.device),
            seed=self.seed,
        )


def _bar(progress: bool, total: int, desc: str):
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="step", unit_scale=True, leave=False)
