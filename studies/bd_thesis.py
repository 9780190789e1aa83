"""Thesis Brownian-dynamics structures (sec. 3.4, 4.3.1, Tables 5.2 / 5.3): generate and analyse.

    python studies/bd_thesis.py --device cuda [--particles 8000] [--phi 0.4] [--psi0 0 12 13 14 15]
        [--preset thesis] [--time-cap 2.0] [--wall-cap SECONDS] [--json out.json] [--out-dir DIR]

For every final surface potential Psi0 [mV] it runs warpgel.protocols.BrownianCoagulation
(dpH step from a stable 30 mV suspension, kappa = 1e8 1/m, Table 3.2 parameters; or the dI
path, kappa rising from kappa/3 at fixed Psi0, as a step or a --ramp-time ramp) until one
percolating cluster holds all but 0.1% of the particles, or until the simulated-time cap
(--time-cap, seconds of coagulation) or the wall-clock cap per potential (--wall-cap). Per run
it prints wall time, steps, particle-steps/s, the time to percolation and to one cluster, the
mean coordination (thesis sec. 4.3.1: about 4.7 at 0 mV and 5.2 at 15 mV) and the
degree-of-heterogeneity measures of the analysis suite: pore-size width a and I_ps
(exclusion probability, Table 5.2), Voronoi 1/k (Table 5.3) and I_df (density fluctuations,
Table 5.2), for the stable suspension too. They should rise with Psi0. Structures that hit a
cap are analysed as they are and flagged.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from warpgel import presets

# thesis values: Table 5.2 (a, b [1e-2], I_ps, I_df), Table 5.3 (k), sec. 4.3.1 (z)
THESIS = {
    "suspension": {"a": 0.265, "b": 2.04e-2, "I_ps": 0.215, "I_df": 20.3, "k": 62.3},
    0.0: {"a": 0.375, "b": 0.901e-2, "I_ps": 0.291, "I_df": 22.0, "k": 8.6, "z": 4.7},
    12.0: {"a": 0.405, "b": 0.314e-2, "I_ps": 0.311, "I_df": 22.3, "k": 6.5},
    13.0: {"a": 0.413, "b": 0.123e-2, "I_ps": 0.315, "I_df": 22.4, "k": 6.0},
    14.0: {"a": 0.474, "b": -1.42e-2, "I_ps": 0.352, "I_df": 23.1, "k": 4.0},
    15.0: {"a": 0.538, "b": -3.76e-2, "I_ps": 0.388, "I_df": 23.7, "k": 2.8, "z": 5.2},
}


def analyse(structure, device: str, pore_points: int, seed: int = 0) -> dict:
    """Degree-of-heterogeneity measures of one structure (thesis ch. 5) and coordination."""
    from warpgel.analysis import Coordination, DensityFluctuation, PoreSizes, Voronoi

    t0 = time.perf_counter()
    out = {}
    pores = PoreSizes(n_points=pore_points, seed=seed, device=device).compute(structure)
    out.update(a=pores.a, b=pores.b, I_ps=pores.I_ps, pores_r2=pores.r2)
    vor = Voronoi().compute(structure)
    out.update(k=vor.k_fit, inv_k=1.0 / vor.k_fit, k_r2=vor.r2, k_empirical=vor.k_empirical)
    out["I_df"] = DensityFluctuation().compute(structure).I_df
    out["z_analysis"] = Coordination(tolerance=0.01).compute(structure).mean
    out["analysis_wall_s"] = time.perf_counter() - t0
    return out


def _fmt(v, f=".3f"):
    return "nan" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, f)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--device", default="auto", help="cpu | cuda | auto")
    ap.add_argument("--particles", dest="n", type=int, default=8000, help="particles N (default 8000)")
    ap.add_argument("--n", dest="n", type=int, default=argparse.SUPPRESS, help=argparse.SUPPRESS)  # old name
    ap.add_argument("--phi", type=float, default=0.4, help="volume fraction (default 0.4)")
    ap.add_argument("--psi0", type=float, nargs="+", default=[0, 12, 13, 14, 15], help="final Psi0 [mV]")
    ap.add_argument("--path", choices=("dpH", "dI"), default="dpH", help="destabilisation path (dpH)")
    ap.add_argument(
        "--ramp-time",
        type=float,
        default=0.0,
        help="destabilisation ramp [s] (0: step change); on the dI path kappa rises linearly from kappa/3",
    )
    ap.add_argument("--time-cap", type=float, default=2.0, help="cap on coagulation time per run [s]")
    ap.add_argument("--wall-cap", type=float, default=None, help="cap on wall time per run [s]")
    ap.add_argument(
        "--secondary-tolerance",
        type=float,
        default=None,
        help="stop only when at most this fraction of the physical contacts is in the secondary minimum",
    )
    ap.add_argument(
        "--rigid-bonds", action="store_true", help="bonds with bending stiffness (rigid clusters)"
    )
    ap.add_argument("--min-time", type=float, default=0.0, help="coagulate at least this long [s]")
    ap.add_argument("--check-interval", type=float, default=1e-3, help="stopping-rule check interval [s]")
    ap.add_argument("--equilibration-time", type=float, default=2e-3, help="suspension stage [s]")
    ap.add_argument("--chunk", type=int, default=256, help="steps per engine call / CUDA graph")
    ap.add_argument("--pore-points", type=int, default=1_000_000, help="pore-probe test points (1e6)")
    ap.add_argument("--no-analysis", action="store_true", help="skip the heterogeneity analysis")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, default=None, help="write all numbers to this JSON file")
    ap.add_argument("--out-dir", type=Path, default=None, help="write bd_<psi>mV.h5 structures here")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument(
        "--preset",
        "--recipe",
        dest="recipe",
        choices=presets.names("bd"),
        default=None,
        help="a shipped BD preset; thesis: the thesis-structure recipe (presets/bd_thesis.toml, "
        "docs/brownian.md): 0 mV by a dpH step, Psi0 > 0 by a dI ramp, stop at one cluster with "
        "a bounded secondary-minimum population (overrides --path, --ramp-time, --secondary-tolerance)",
    )
    args = ap.parse_args(argv)
    recipe = presets.load("bd", args.recipe) if args.recipe else None
    if recipe is not None:  # the preset's values (per-Psi0 rules: recipe.values below)
        args.path = recipe.params.get("path", args.path)
        args.ramp_time = recipe.params.get("ramp_time", args.ramp_time)
        args.secondary_tolerance = recipe.params.get("secondary_tolerance", args.secondary_tolerance)

    from warpgel.device import describe, resolve
    from warpgel.errors import WarpgelError
    from warpgel.protocols import BrownianCoagulation

    dev = resolve(args.device)
    print(
        f"device: {describe(dev)}; N = {args.n}, phi = {args.phi}, path = {args.path}, "
        f"ramp {args.ramp_time:g} s",
        flush=True,
    )
    rows, report = [], {"device": describe(dev), "n": args.n, "phi": args.phi, "runs": []}
    for k in ("path", "ramp_time", "secondary_tolerance", "recipe"):
        report[k] = getattr(args, k)
    t_all = time.perf_counter()
    for psi in args.psi0:
        path = args.path if psi > 0 else "dpH"  # 0 mV: no double layer to screen; a dpH step
        kw = dict(
            n_particles=args.n,
            phi=args.phi,
            psi0=psi * 1e-3,
            path=path,
            ramp_time=args.ramp_time if path == args.path else 0.0,
            device=dev,
            seed=args.seed,
            max_time=args.time_cap,
            max_wall_time=args.wall_cap,
            secondary_tolerance=args.secondary_tolerance,
            min_time=args.min_time,
            rigid_bonds=args.rigid_bonds,
            check_interval=args.check_interval,
            equilibration_time=args.equilibration_time,
            chunk=args.chunk,
        )
        if recipe is not None:
            kw.update(recipe.values(kw))
        try:
            proto = BrownianCoagulation(**kw)
            plan = proto.plan()
            res = proto.run(progress=not args.no_progress)
        except WarpgelError as e:
            print(f"psi0 = {psi} mV: error: {e}", file=sys.stderr)
            return 2
        r = res.results
        t1 = r["coagulation_time"] if r["converged"] else math.nan
        state = "one cluster" if r["converged"] else ("wall cap" if r["wall_capped"] else "time cap")
        print(
            f"psi0 = {psi:g} mV [{state}]: wall {r['wall_time']:.1f} s "
            f"(coagulation {r['wall_time_coagulation']:.1f} s), {r['coagulation_steps']} steps "
            f"(dt {plan['dt']:.3g} s), {r['particle_steps_per_second']:.3g} particle-steps/s, "
            f"percolation at {_fmt(r['percolation_time'], '.4g')} s, one cluster at {_fmt(t1, '.4g')} s, "
            f"largest {r['largest_cluster_fraction']:.4f}, z = {r['z']:.3f} "
            f"(bonds/particle {r['bonds_per_particle']:.3f}; thesis {THESIS.get(psi, {}).get('z', '-')}), "
            f"barrier {r['barrier_kT']:.2f} kT, "
            f"secondary-minimum contacts {100 * r['secondary_contacts_fraction']:.1f}%, "
            f"max interpenetration {100 * r['interpenetration_max_d0']:.2f}% d0; "
            f"{r['rebuilds']} rebuilds, {r['graph_captures']} graph captures, "
            f"{r['uncaptured_steps']} uncaptured steps",
            flush=True,
        )
        run = {"psi0_mV": psi, "results": {k: np.asarray(v).tolist() for k, v in r.items()}}
        run["plan"] = {k: plan[k] for k in ("dt", "r_cut", "skin", "check_steps", "equilibration_steps")}
        if args.out_dir is not None:
            run["file"] = str(res.write(args.out_dir / f"bd_{psi:g}mV.h5"))
        if not args.no_analysis:
            if not rows:
                sus = analyse(res.suspension_structure(), dev, args.pore_points, args.seed)
                rows.append(("suspension", sus))
                report["suspension"] = sus
            run["analysis"] = analyse(res.structure, dev, args.pore_points, args.seed)
            rows.append((psi, run["analysis"]))
        report["runs"].append(run)
    report["wall_time_total"] = time.perf_counter() - t_all
    if rows:
        print("\nstructure      a (thesis)       I_ps (thesis)    1/k (thesis)     I_df (thesis)    z")
        for key, m in rows:
            th = THESIS.get(key, {})
            name = "suspension" if key == "suspension" else f"{key:g} mV"
            print(
                f"{name:<14} {_fmt(m['a'])} ({_fmt(th.get('a'))})  "
                f"{_fmt(m['I_ps'])} ({_fmt(th.get('I_ps'))})  "
                f"{_fmt(m['inv_k'])} ({_fmt(1 / th['k'] if 'k' in th else None)})  "
                f"{_fmt(m['I_df'], '.2f')} ({_fmt(th.get('I_df'), '.1f')})  {_fmt(m['z_analysis'], '.2f')}"
            )
        final = [m for k, m in rows if k != "suspension"]
        trend = {
            q: bool(np.all(np.diff([m[q] for m in final]) > 0)) if len(final) > 1 else None
            for q in ("a", "inv_k", "I_df")
        }
        report["rising_with_psi0"] = trend
        print(f"rising with Psi0 (Tables 5.2, 5.3): {trend}")
    print(f"total wall time {report['wall_time_total']:.1f} s")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
