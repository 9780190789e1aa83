"""`warpgel demo`: the thesis workflow in miniature.

A void-expansion structure (ch. 6) is generated, bonded and relaxed, characterised with the
whole analysis suite (ch. 4, 5) and plotted: ``demo.h5`` (docs/format.md layout),
``demo_report.json`` and one figure per method in ``demo_plots/``. On CPU the structure has
300 particles (about a minute); on a GPU the thesis size, 8000.
"""

from __future__ import annotations

import time
from pathlib import Path


def register(sub):
    from ..cli import add_common
    from ..io.paths import path_arg

    p = sub.add_parser("demo", help="generate a small VEM gel, analyse and plot it (CPU or GPU)")
    p.add_argument(
        "-o", "--output", type=path_arg, default="demo.h5", help="output HDF5 file (default demo.h5)"
    )
    p.add_argument("--ns", type=int, default=None, help="structure particles (300 on CPU, 8000 on GPU)")
    p.add_argument("--phi", type=float, default=0.4, help="structure volume fraction (default 0.4)")
    p.add_argument("--plots", type=path_arg, default=Path("demo_plots"), help="figure folder")
    add_common(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from .. import device as _device
    from ..analysis.report import Options, analyze, write_report
    from ..errors import InputError
    from ..io.paths import Output, check_outputs
    from ..protocols import VoidExpansion
    from ..viz.plots import plot_report

    dev = _device.resolve(args.device)
    ns = args.ns if args.ns is not None else (8000 if dev.startswith("cuda") else 300)
    if ns < 50:
        raise InputError(f"--ns must be at least 50 for a meaningful demo, got {ns}")
    out = Path(args.output)
    report = out.with_name(out.stem + "_report.json")
    check_outputs(
        [Output(out, "-o", "hdf5"), Output(report, "-o", "json"), Output(args.plots, "--plots", "dir")]
    )
    t0 = time.perf_counter()
    # Coarser void growth (r_V0 = 0.02 r_S, the thesis uses 0.005 r_S) keeps the demo short.
    vem = VoidExpansion(
        ns=ns, n=0.5, phi=args.phi, r_v0=0.02 * 0.25e-6, stage3_dphi=0.06, device=dev, seed=args.seed
    )
    res = vem.run(progress=not args.no_progress)
    out = res.write(args.output)
    t1 = time.perf_counter()
    report = analyze(res.structure, "all", Options(device=dev, seed=args.seed, pore_points=200_000))
    rep_path = write_report(Path(out).with_name(Path(out).stem + "_report.json"), report)
    figs = plot_report(report, args.plots)
    r = res.results
    sp = report["straight_paths"]
    print(
        f"VEM on {dev}: {ns} structure particles, {vem.nv} voids, inflection q_i = {r['q_i']:.3f} "
        f"(q_i n^1/3 = {r['q_i_n13']:.3f}, thesis 0.82), Phi_T,i = {r['phi_T_i']:.3f} (thesis 0.62); "
        f"final z = {r['z_final']:.2f}, {r['n_bonds']} bonds, "
        f"max overlap {100 * r['overlap_max_rel']:.2f}% d_S "
        f"[{t1 - t0:.0f} s] -> {out}"
    )
    print(
        f"analysis: z = {report['coordination']['mean']:.2f}, straight paths lambda = {sp['lambda']:.2f}, "
        f"SPmean = {sp['mean_length']:.2f}, pores a = {report['pore_sizes']['a']:.3f}, "
        f"Voronoi k = {report['voronoi']['k_empirical']:.2f} [{time.perf_counter() - t1:.0f} s] "
        f"-> {rep_path}, "
        f"{len(figs)} figures in {args.plots}/"
    )
    return 0
