"""What a coagulation check measures: clusters and percolation (warpgel.analysis.clusters),
bonds, coordination, the secondary-minimum population, bond interpenetration."""

from __future__ import annotations

import math

import numpy as np

from ...analysis.clusters import bond_clusters
from ...dlvo import DLVO
from . import engine_setup as es

SERIES = (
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
    "secondary_fraction",
)


def check(sim, model: DLVO, state, p) -> bool:
    """Append one series row (SERIES) to state.series and test the stopping rule: one
    percolating cluster, at most unbonded_tolerance outside it, at least min_time, and (when
    given) at most secondary_tolerance of the contacts in the secondary minimum.
    Sets state.values, state.clusters = (labels, sizes, wraps); returns converged."""
    bonds = sim.bonds()
    if math.isfinite(state.t_percolation):
        # bonds are permanent: once the largest cluster spans the box it keeps spanning,
        # so the (host) winding test is skipped from then on
        lab, sizes, _ = bond_clusters(sim.n, bonds)
        wraps = np.array(sim.box.periodic, dtype=bool)
    else:
        lab, sizes, wraps = bond_clusters(sim.n, bonds, sim.positions, sim.box)
    deg = np.bincount(bonds.ravel(), minlength=sim.n)
    t = state.steps * sim.dt
    periodic = np.array(sim.box.periodic)
    perc = bool(np.any(periodic) and np.all(wraps[periodic]))
    row = {
        "time": t,
        "step": state.steps,
        "bonded_fraction": float(np.mean(deg > 0)),
        "bonds_per_particle": 2.0 * len(bonds) / sim.n,
        "coordination": es.coordination(sim, p.eps),  # may rebuild the neighbour list first
        "largest_cluster": int(sizes[0]),
        "n_clusters": int(len(sizes)),
        "percolating": int(perc),
        "surface_potential": model.surface_potential,
        "kappa": model.kappa,
    }
    sec = row["secondary_fraction"] = secondary_fraction(sim, model, bonds)
    for k in SERIES:
        state.series[k].append(row[k])
    state.values = row
    state.clusters = (lab, sizes, wraps)
    if perc and not math.isfinite(state.t_percolation):
        state.t_percolation = t
    outside = (sim.n - int(sizes[0])) / sim.n
    done = perc and outside <= p.unbonded_tolerance and t >= p.min_time * (1 - 1e-12)
    if p.secondary_tolerance is not None:
        done = done and sec <= p.secondary_tolerance
    return done


def secondary_fraction(sim, model: DLVO, bonds: np.ndarray | None = None) -> float:
    """Fraction of physical contacts (bonded pairs + pairs in the secondary-minimum well)
    that sit unbonded in the secondary minimum.

    A pair counts as trapped in the secondary minimum when it is unbonded and its centre
    distance lies between the barrier top r_max and r_sec + (r_sec - r_max); 0 when the
    potential has no secondary minimum.
    """
    ext = model.extrema()
    if not ext.exists or sim.n < 2:
        return 0.0
    r_hi = ext.r_sec + (ext.r_sec - ext.r_max)
    b = sim.bonds() if bonds is None else np.asarray(bonds)
    n_sec = sim.unbonded_in_shell(ext.r_max, r_hi)  # on the device: the DLVO cut-off covers r_hi
    if n_sec is None:
        n_sec = host_unbonded_in_shell(sim, b, ext.r_max, r_hi)
    phys = len(b) + n_sec
    return n_sec / phys if phys else 0.0


def host_unbonded_in_shell(sim, bonds: np.ndarray, r_lo: float, r_hi: float) -> int:
    """The host search (cKDTree) for sim.unbonded_in_shell: unbonded pairs, r_lo < r <= r_hi."""
    from scipy.spatial import cKDTree

    x = sim.positions
    L = sim.box.L
    pairs = cKDTree(np.mod(x, L), boxsize=L).query_pairs(r_hi, output_type="ndarray")
    if len(pairs) == 0:
        return 0
    dist = np.linalg.norm(sim.box.minimum_image(x[pairs[:, 1]] - x[pairs[:, 0]]), axis=1)
    n = np.int64(sim.n)
    key = np.sort(pairs, axis=1).astype(np.int64) @ np.array([n, 1], dtype=np.int64)
    b = np.asarray(bonds)
    bkey = np.sort(b, axis=1).astype(np.int64) @ np.array([n, 1], dtype=np.int64) if len(b) else key[:0]
    bonded = np.isin(key, bkey)
    return int(np.sum(~bonded & (dist > r_lo) & (dist <= r_hi)))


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
