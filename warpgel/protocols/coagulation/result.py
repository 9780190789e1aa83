"""The coagulation result: the gel (with bonds and cluster ids), series, scalars, parameters."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...structure import Structure
from ..base import Result
from . import engine_setup as es
from .observe import interpenetration, secondary_fraction


@dataclass
class CoagulationResult(Result):
    """Final structure (with bonds), cluster ids, series, scalar results and parameters;
    written with /structure/cluster_id and /snapshots/suspension (docs/format.md)."""

    cluster_id: np.ndarray = None
    suspension: np.ndarray = None

    def __post_init__(self):
        if self.suspension is not None and "suspension" not in self.snapshots:
            self.snapshots = {"suspension": {"positions": self.suspension, "radii": self.structure.radii}}
        if self.cluster_id is not None and "structure" not in self.extra:
            self.extra = {"structure": {"cluster_id": np.asarray(self.cluster_id).astype(np.int32)}}

    def suspension_structure(self) -> Structure:
        """The stable suspension (stage 1) as a Structure."""
        s = self.structure
        return Structure(self.suspension, s.radii, s.box, s.kind)


def final_results(proto, st, converged: bool, clusters, wall: float) -> dict:
    """The scalar results of a finished coagulation stage (state st, final clusters)."""
    sim, plan, p = st.sim, st.plan, proto.config
    lab, sizes, wraps = clusters
    d, dt, steps = p.diameter, sim.dt, st.steps
    bonds = sim.bonds()
    gaps = es.bond_gaps(sim)
    final = st.force.model
    ext = final.extrema()
    wall_c = wall - st.wall_equilibration
    out = {
        "converged": int(converged),
        "wall_capped": int(st.wall_capped),
        "coagulation_time": steps * dt,
        "coagulation_steps": steps,
        "percolation_time": st.t_percolation,
        "equilibration_steps": plan["equilibration_steps"],
        "dt": dt,
        "dt_suspension": plan["dt_suspension"],
        "rms_step_d0": plan["time_step"]["rms_step"] / d,
        "bond_stiffness": plan["bond_stiffness"],
        "skin_d0": plan["skin"] / d,
        "n_bonds": len(bonds),
        "bonds_per_particle": 2.0 * len(bonds) / sim.n,
        "z": es.coordination(sim, p.eps),
        "largest_cluster_fraction": float(sizes[0]) / sim.n,
        "percolating": int(bool(np.all(wraps[np.array(sim.box.periodic)]))),
        "wraps": wraps.astype(np.int8),
        "unbonded_fraction": float(np.mean(np.bincount(bonds.ravel(), minlength=sim.n) == 0)),
        "n_clusters": int(len(sizes)),
        "barrier_kT": ext.barrier,
        "secondary_minimum_d0": ext.r_sec / d if ext.exists else math.nan,
        "secondary_minimum_kT": ext.v_sec if ext.exists else math.nan,
        "secondary_contacts_fraction": secondary_fraction(sim, final, bonds),
        "wall_time": wall,
        "wall_time_equilibration": st.wall_equilibration,
        "wall_time_coagulation": wall_c,
        "steps_per_second": steps / wall_c if wall_c > 0 else math.nan,
        "particle_steps_per_second": steps * sim.n / wall_c if wall_c > 0 else math.nan,
        "phi": float(sim.structure().volume_fraction),
        **sim.graph_counts,
    }
    out.update(interpenetration(gaps, d))
    return out
