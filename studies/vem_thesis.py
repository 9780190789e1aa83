"""Thesis chapter 6 with the void expansion method: q_i n^(1/3) (eq. 6.4), Phi_T,i (eq. 6.5),
beta (eq. 6.9), and the sweeps of Fig. 6.4 (Phi_S) and Fig. 6.7 (Kn = kn,V / kn,S).

    python studies/vem_thesis.py --device cuda                       # n = 0.25 0.5 1 2, N_S = 8000
    python studies/vem_thesis.py --device cuda --quick               # the same, shorter stage III
    python studies/vem_thesis.py --device cuda --phi-list 0.2 0.3 0.4 0.55 --n 0.5
    python studies/vem_thesis.py --device cuda --kn-ratio 1e-6 1e-4 1e-2 1e-1 --n 0.5
    python studies/vem_thesis.py --device cpu --ns 500 --n 0.5       # a CPU-sized check

Each run prints q_i, q_i n^(1/3), Phi_T,i, z_i, slope_i, beta (+ R^2), the number of relaxation
cycles that hit their step cap, steps, wall time and particle-steps per second.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default="auto")
    p.add_argument("--ns", type=int, default=8000)
    p.add_argument("--n", type=float, nargs="+", default=[0.25, 0.5, 1.0, 2.0], help="N_V / N_S values")
    p.add_argument("--phi", type=float, default=0.4)
    p.add_argument("--phi-list", type=float, nargs="+", default=None, help="Fig. 6.4 sweep of Phi_S")
    p.add_argument("--kn-ratio", type=float, nargs="+", default=None, help="Fig. 6.7 sweep of kn,V/kn,S")
    p.add_argument("--kn-s", type=float, default=1e3)
    p.add_argument("--r-v0", type=float, default=0.005, help="initial void radius / r_S (default 0.005)")
    p.add_argument("--seed", type=int, nargs="+", default=[1])
    p.add_argument("--force-ratio", type=float, default=None, help="growth relaxation force-ratio tolerance")
    p.add_argument("--overlap", type=float, default=None, help="growth relaxation overlap tolerance / r_S")
    p.add_argument("--max-steps", type=int, default=None, help="growth relaxation step cap")
    p.add_argument("--mode", default=None, help="growth relaxation mode: quickmin | descent | damped")
    p.add_argument("--steps", type=int, default=None, help="growth relaxation: fixed steps per cycle")
    p.add_argument("--void-mass-floor", type=float, default=None)
    p.add_argument("--safety", type=float, default=None)
    p.add_argument("--timestep", default=None, help="fixed | per_cycle (PFC3D-style automatic step)")
    p.add_argument("--stage3-dphi", type=float, default=None)
    p.add_argument("--no-graph", action="store_true", help="plain launches instead of CUDA graphs")
    p.add_argument("--quick", action="store_true", help="short stage III (stage3_dphi 0.05), few snapshots")
    p.add_argument("--json", default=None, help="write all results to this JSON file")
    p.add_argument("--out-dir", default=None, help="write one .h5 run file per run here")
    p.add_argument(
        "--checkpoint-dir",
        default=None,
        help="resumable runs: each run checkpoints to DIR/<run>.ckpt.h5 and, when done, writes its "
        "row to DIR/<run>.row.json; a rerun skips finished runs and resumes checkpointed ones",
    )
    p.add_argument("--checkpoint-every", type=int, default=5, help="growth cycles between checkpoints")
    p.add_argument(
        "--wall-limit", type=float, default=None, help="pause (checkpoint) all runs after this many s"
    )
    return p.parse_args(argv)


def runs(args):
    """(label, VoidExpansion keyword dict) for every requested run."""
    base = {"ns": args.ns, "phi": args.phi, "kn_s": args.kn_s, "ks_s": args.kn_s * 1e-5}
    base["r_v0"] = args.r_v0 * 0.25e-6
    relax = {
        k: v
        for k, v in (
            ("force_ratio", args.force_ratio),
            ("overlap", args.overlap),
            ("max_steps", args.max_steps),
            ("mode", args.mode),
            ("steps", args.steps),
        )
        if v is not None
    }
    if relax:
        base["relax"] = relax
    for k in ("void_mass_floor", "safety", "stage3_dphi", "timestep"):
        v = getattr(args, k)
        if v is not None:
            base[k] = v
    if args.quick:
        base.setdefault("stage3_dphi", 0.05)
        base["snapshot_every"] = 10
    out = []
    for seed in args.seed:
        if args.kn_ratio:
            for kr in args.kn_ratio:
                for n in args.n:
                    kn_v = kr * args.kn_s
                    kw = {**base, "n": n, "kn_v": kn_v, "ks_v": kn_v * 1e-4, "seed": seed}
                    out.append((f"Kn={kr:g} n={n:g} seed={seed}", kw))
        elif args.phi_list:
            for phi in args.phi_list:
                for n in args.n:
                    out.append(
                        (f"phi={phi:g} n={n:g} seed={seed}", {**base, "phi": phi, "n": n, "seed": seed})
                    )
        else:
            for n in args.n:
                out.append((f"n={n:g} seed={seed}", {**base, "n": n, "seed": seed}))
    return out


def main(argv=None) -> int:
    args = parse(argv)
    from warpgel.errors import RunPaused
    from warpgel.io.atomic import atomic_path
    from warpgel.protocols import VoidExpansion

    if args.wall_limit is not None and not args.checkpoint_dir:
        raise SystemExit("--wall-limit needs --checkpoint-dir")
    rows = []
    t_all = time.perf_counter()
    for label, kw in runs(args):
        tag = label.replace(" ", "_").replace("=", "")
        ck = done = None
        if args.checkpoint_dir:
            ck = Path(args.checkpoint_dir) / f"{tag}.ckpt.h5"
            done = ck.with_name(f"{tag}.row.json")
            if done.exists():
                rows.append(json.loads(done.read_text()))
                print(f"{label:28s} done earlier: q_i={rows[-1]['q_i']}", flush=True)
                continue
        left = None if args.wall_limit is None else args.wall_limit - (time.perf_counter() - t_all)
        if left is not None and left <= 0:
            print(f"{label:28s} not started (wall limit)", flush=True)
            continue
        try:
            if ck is not None and ck.exists():
                res = VoidExpansion.resume(ck, device=args.device, wall_limit_s=left)
            else:
                extra = {"checkpoint": str(ck), "checkpoint_every": args.checkpoint_every} if ck else {}
                vem = VoidExpansion(**kw, device=args.device, graph=not args.no_graph, **extra)
                res = vem.run(progress=False, wall_limit_s=left)
        except RunPaused as e:
            print(f"{label:28s} paused: {e}", flush=True)
            continue
        r = res.results
        n_particles = r["ns"] + r["nv"]
        row = {
            "label": label,
            **{k: (v if not isinstance(v, dict) else None) for k, v in kw.items() if k != "relax"},
            "relax": kw.get("relax"),
            "n": r["n"],
            "nv": r["nv"],
            **{
                k: r.get(k)
                for k in (
                    "q_i",
                    "q_i_n13",
                    "phi_T_i",
                    "z_i",
                    "slope_i",
                    "slope_i_n13",
                    "beta",
                    "beta_err",
                    "beta_r2",
                    "inflection_method",
                    "z_final",
                    "overlap_mean_rel",
                    "overlap_max_rel",
                    "cycles",
                    "cycles_capped",
                    "blowup_capped",
                    "steps_total",
                    "stopped_by",
                    "dt",
                    "wall_time_s",
                    "wall_time_growth_s",
                    "steps_per_s",
                    "rebuilds",
                    "graph_captures",
                    "uncaptured_steps",
                )
            },
            "particle_steps_per_s": r["steps_per_s"] * n_particles,
            "device": res.device,
        }
        rows.append(row)
        if done is not None:
            with atomic_path(done) as tmp:
                tmp.write_text(json.dumps(row, default=str))
        if args.out_dir:
            Path(args.out_dir).mkdir(parents=True, exist_ok=True)
            res.write(Path(args.out_dir) / (label.replace(" ", "_").replace("=", "") + ".h5"))

        def f(k, fmt=".3f", row=row):
            v = row.get(k)
            return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)

        print(
            f"{label:28s} q_i={f('q_i', '.4f')} q_i n^1/3={f('q_i_n13')} Phi_T,i={f('phi_T_i')} "
            f"z_i={f('z_i', '.2f')} dz/dq_i={f('slope_i', '.2f')} beta={f('beta')} (R2 {f('beta_r2')}) "
            f"z_final={f('z_final', '.2f')} maxov={100 * row['overlap_max_rel']:.2f}%d "
            f"capped={row['cycles_capped']}/{row['cycles']} steps={row['steps_total']} "
            f"wall={row['wall_time_s']:.1f}s ({row['particle_steps_per_s']:.3g} particle-steps/s) "
            f"rebuilds={row['rebuilds']} captures={row['graph_captures']} "
            f"uncaptured={row['uncaptured_steps']} "
            f"[{row['device']}]",
            flush=True,
        )
    good = [r for r in rows if r.get("q_i_n13") is not None and not math.isnan(r["q_i_n13"])]
    if good:
        import numpy as np

        q = np.array([r["q_i_n13"] for r in good])
        p = np.array([r["phi_T_i"] for r in good])
        b = np.array([r["beta"] for r in good if r.get("beta") is not None and not math.isnan(r["beta"])])
        print(
            f"mean q_i n^1/3 = {q.mean():.3f} +- {q.std():.3f} (thesis 0.82 +- 0.01); "
            f"Phi_T,i = {p.mean():.3f} +- {p.std():.3f} (thesis 0.623 +- 0.009); "
            + (f"beta = {b.mean():.3f} +- {b.std():.3f} (thesis 0.37 +- 0.04)" if b.size else "beta: n/a")
        )
    print(f"total wall time {time.perf_counter() - t_all:.1f} s")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"args": vars(args), "runs": rows}, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
