"""The VEM result: the final structure, the growth series, scalar results and snapshots."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from ...structure import VOID
from ..base import Result


@dataclass
class VoidExpansionResult(Result):
    """Everything a VEM run produced (SI units).

    structure: final bonded structure particles (kind 0); series: one entry per growth cycle
    (index k = the state stored as snapshot k); results: q_i, z_i, slope_i, phi_T_i, n,
    z_final, overlap_mean, overlap_max, ...; snapshots: k -> {"positions", "radii", "kind",
    "q"} (all particles, before growth k + 1); relax_log: every relaxation of the run."""

    relax_log: list = field(default_factory=list)


def inflection_results(vem, arrays: dict) -> dict:
    """Step 5: the inflection analysis of z(q) (eqs. 6.4-6.5), or the reason it failed."""
    from ...analysis import inflection as infl

    results: dict = {"n": vem.n, "ns": vem.ns, "nv": vem.nv, "phi": vem.phi}
    try:
        a = infl.analyze_z_of_q(arrays["q"], arrays["z"], vem.phi, vem.n)
    except InputError as e:
        a = {"inflection_error": str(e)}
    results.update(a)
    return results


def run_results(g, arrays: dict, k_star: int, growth_steps: int, growth_wall: float, wall: float) -> dict:
    """Counts and timings of the growth stage."""
    log = g.relax_log
    return {
        "final_snapshot": k_star,
        "z_snapshot": float(arrays["z"][k_star]),
        "q_snapshot": float(arrays["q"][k_star]),
        "cycles": g.cycle,
        "cycles_capped": int(arrays["relax_capped"].sum()),
        "blowup_capped": int(sum(1 for r in log if r["stage"] == "blowup" and r["reason"] == "cap")),
        "relax_steps_total": int(arrays["relax_steps"].sum()),
        "steps_total": int(growth_steps),
        "stopped_by": g.stopped_by,
        "dt": float(g.sim.dt),
        "wall_time_growth_s": growth_wall,
        "wall_time_s": wall,
        "steps_per_s": growth_steps / max(growth_wall, 1e-9),
        **g.sim.graph_counts,
    }


def snapshots(vem, positions: list, arrays: dict, kind: np.ndarray, k_star: int) -> dict:
    """Every `snapshot_every`-th stored snapshot, and the chosen final one."""
    is_v = kind == VOID
    out = {}
    for k, x in enumerate(positions):
        if k % vem.snapshot_every == 0 or k == k_star:
            r = np.where(is_v, vem.r_v0 * (k + 1), vem.r_s)
            out[f"{k:05d}"] = {"positions": x, "radii": r, "kind": kind, "q": float(arrays["q"][k])}
    return out
