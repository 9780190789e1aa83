"""`warpgel demo`: the thesis workflow end to end in miniature.

    1 generate   void expansion (ch. 6): z(q), the inflection q_i        -> demo.h5
    2 bond, relax  contact bonds within (1 + eps)(r_i + r_j), steepest
                 descent in the gel model of Table 8.1 (sec. 8.2.2)      -> demo_gel.h5
    3 analyse    the whole suite (ch. 4, 5)                              -> demo_report.json
    4 shear      oscillatory shear between particle plates (sec. 8.2.5):
                 G', G'' per oscillation and G'p                        -> demo_shear.h5
    figures      the thesis figures the files support, one per method   -> demo_plots/
    recording    one recording per step (Rerun; needs rerun-sdk)        -> demo.rrd

`-o` names the first file; the others take its stem. Sizes (`--size`): tiny (the test),
small (default on CPU, a few minutes on two cores) and large (default on a GPU: the thesis'
8000 structure particles). The void growth is coarser than the thesis' (r_V0 = 0.02 r_S
against 0.005 r_S) and the shear test short (a few oscillations of a few thousand steps, the
stress from the Love sum over the sample instead of measurement spheres, which hold one or
two particles in so small a sample): a demonstration, not a thesis number.
"""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

R_S = 0.25e-6  # m, structure particle radius (thesis)
SIZES = {
    "tiny": {"ns": 60, "dq": 0.04, "layers": 2, "cycles": 2, "steps": 1000, "samples": 16, "pores": 20_000},
    "small": {
        "ns": 300,
        "dq": 0.02,
        "layers": 2,
        "cycles": 3,
        "steps": 3000,
        "samples": 32,
        "pores": 200_000,
    },
    "large": {
        "ns": 8000,
        "dq": 0.02,
        "layers": 3,
        "cycles": 5,
        "steps": 10_000,
        "samples": 64,
        "pores": 10**6,
    },
}


def register(sub):
    from ..cli import add_common
    from ..io.paths import path_arg

    p = sub.add_parser("demo", help="generate, bond, analyse and shear a small VEM gel (CPU or GPU)")
    p.add_argument(
        "-o", "--output", type=path_arg, default=Path("demo.h5"), help="first output file (demo.h5)"
    )
    p.add_argument("--size", choices=list(SIZES), default=None, help="tiny | small (CPU) | large (GPU)")
    p.add_argument("--ns", type=int, default=None, help="structure particles (default: from --size)")
    p.add_argument("--phi", type=float, default=0.4, help="structure volume fraction (default 0.4)")
    p.add_argument("--plots", type=path_arg, default=None, help="figure folder (default <stem>_plots)")
    p.add_argument("--no-rerun", action="store_true", help="write no recording")
    add_common(p)
    p.set_defaults(func=run)


def gel_model():
    """The gel's contact model, thesis Table 8.1 (kn = 100 N/m, ks = kn / 10, alpha = 0.9)."""
    from ..engine import ContactModel

    return ContactModel(
        kn=100.0,
        ks=10.0,
        density=3690.0,
        friction=0.0,
        damping=0.9,
        bond_normal_strength=1e-4,
        bond_shear_strength=1e-6,
    )


class Recordings:
    """One RerunRecorder per step, merged into one file at the end (none without rerun-sdk)."""

    def __init__(self, path: Path, on: bool):
        self.path, self.parts = path, []
        self.on = on and importlib.util.find_spec("rerun") is not None
        self.folder = path.with_suffix(".parts")

    def recorder(self, tag: str, **kw):
        if not self.on:
            return None
        from ..viz import RerunRecorder

        self.folder.mkdir(parents=True, exist_ok=True)
        part = self.folder / f"{len(self.parts) + 1}_{tag}.rrd"
        part.unlink(missing_ok=True)
        rec = RerunRecorder(
            part, app_id=f"warpgel_demo_{tag}", name=f"demo {len(self.parts) + 1}: {tag}", **kw
        )
        self.parts.append(rec)
        return rec

    def merge(self) -> Path | None:
        import shutil

        from ..viz import merge_recordings

        for r in self.parts:
            r.close()
        files = [r.path for r in self.parts if r.path.exists()]
        if not files:
            return None
        merge_recordings(files, self.path)
        shutil.rmtree(self.folder, ignore_errors=True)
        return self.path


def subscribed(protocol, rec):
    if rec is not None:
        protocol.subscribe(rec)
    return protocol


def bond_and_relax(structure, model, device, seed, rec, eps=0.01):
    """Bond neighbours within (1 + eps)(r_i + r_j) and relax by steepest descent (the
    `Relax` protocol, recorded); returns (structure, RelaxResult, bonds)."""
    from ..engine import Simulation
    from ..protocols import Relax
    from ..structure import STRUCTURE

    s = structure.select(structure.kind == STRUCTURE)
    r = float(s.radii.max())
    sim = Simulation(s, model, device=device, seed=seed, skin=max(0.2, 2.5 * eps) * r)
    sim.install_bonds(eps=eps)
    relax = Relax(mode="descent", overlap=1e-4, force_ratio=1e-3, max_steps=20_000, check_every=128)
    res = subscribed(relax, rec).run(sim)
    return sim.structure(), res, sim.n_bonds


def shear(structure, model, size: dict, device, seed, rec):
    """Oscillatory shear of the bonded gel between plates cut from it (warpgel.mechanics
    drivers), reported as protocol events: a chunk per sample, a cycle per oscillation."""
    from ..engine import Simulation
    from ..mechanics import ShearRun, build_rheometer
    from ..protocols.events import EventBus

    # plates of up to size["layers"] particle layers (2 r_max each); two plates fit in Lz
    layers = max(1, min(size["layers"], int(structure.box.lengths[2] / (4 * structure.radii.max()))))
    rh = build_rheometer(structure, layers=layers)
    sim = Simulation(rh.structure, rh.model_for(model), device=device, seed=seed)
    run = ShearRun(
        sim,
        rh,
        cycles=size["cycles"],
        steps_per_cycle=size["steps"],
        samples_per_cycle=size["samples"],
        spheres=None,
        stress_source="sample",
    )
    bus = EventBus("shear")
    if rec is not None:
        bus.subscribe(rec)

    def emit(kind, **kw):
        bus.emit(kind, stage="oscillation", sim=sim, step=sim.step_count, time=sim.time, **kw)

    emit("start", message=f"{size['cycles']} oscillations of {size['steps']} steps, h = {rh.h:.3g} m")

    def sample(k, row):  # the sample's time is the event's sim_time
        values = {key: v for key, v in row.items() if key != "time"}
        emit("chunk", index=k, values={**values, "stress_xz": row["stress_xz_sample"]})

    while not run.finished:
        run.advance(sample)
        osc = run.result().oscillations
        values = {k: float(osc[k][-1]) for k in ("G_prime", "G_double_prime", "strain_amplitude")}
        emit("cycle", index=run.cycle, values=values)
    res = run.result()
    emit("end", data={"result": res}, message=f"G'p = {res.results['G_prime_plateau']:.4g} Pa")
    return rh, res


def write_shear(path, rh, res, model, source) -> Path:
    """The shear run file: /series per sample and per oscillation, /results, /params."""
    from ..io import hdf5

    series = {**res.series, **res.oscillations}
    params = {
        "protocol": "shear",
        "input": str(source),
        "kn": model.kn,
        "frequency": res.results["frequency"],
    }
    return hdf5.write(path, rh.structure, series=series, results=res.results, params=params)


class Lap:
    """Wall time since the last call, as text."""

    def __init__(self):
        self.t = time.perf_counter()

    def __call__(self) -> str:
        t, self.t = self.t, time.perf_counter()
        return f"{self.t - t:.0f} s"


def void_expansion(size: dict, args, dev: str):
    """Step 1's protocol (coarse growth, r_V0 = size["dq"] r_S), its parameters checked."""
    from ..protocols import VoidExpansion

    return VoidExpansion(
        ns=size["ns"],
        n=0.5,
        phi=args.phi,
        r_v0=size["dq"] * R_S,
        stage3_dphi=0.06,
        device=dev,
        seed=args.seed,
    )


def generate(vem, size: dict, args, dev: str, rec, lap):
    """Step 1: the void expansion -> run file."""
    res = subscribed(vem, rec).run(progress=not args.no_progress)
    res.write(args.output)
    r = res.results
    print(
        f"1 VEM on {dev}: {size['ns']} structure particles, {vem.nv} voids, q_i = {r['q_i']:.3f} "
        f"(q_i n^1/3 = {r['q_i_n13']:.3f}, thesis 0.82), Phi_T,i = {r['phi_T_i']:.3f} (thesis 0.62) "
        f"[{lap()}] -> {args.output}"
    )
    return res


def run(args) -> int:
    from .. import device as _device
    from ..analysis.report import Options, analyze, write_report
    from ..errors import InputError
    from ..io import hdf5
    from ..io.paths import Output, check_outputs, kind_of
    from ..viz.plots import plot_report, plot_results

    dev = _device.resolve(args.device)
    size = dict(SIZES[args.size or ("large" if dev.startswith("cuda") else "small")])
    size["ns"] = size["ns"] if args.ns is None else args.ns
    if size["ns"] < 50:
        raise InputError(f"--ns must be at least 50 for a meaningful demo, got {size['ns']}")
    stem = Path(args.output).with_suffix("")
    files = {k: Path(f"{stem}_{k}") for k in ("gel.h5", "report.json", "shear.h5")}
    plots = args.plots or Path(f"{stem}_plots")
    outs = [Output(args.output, "-o", "hdf5"), Output(plots, "--plots", "dir")]
    outs += [Output(f, "-o", kind_of(f)) for f in files.values()]
    if not args.no_rerun:
        outs.append(Output(Path(f"{stem}.rrd"), "-o", "rrd"))
    check_outputs(outs)
    vem = void_expansion(size, args, dev)  # bad parameters stop here, before any file is made
    recs, lap = Recordings(Path(f"{stem}.rrd"), not args.no_rerun), Lap()

    res = generate(vem, size, args, dev, recs.recorder("vem"), lap)
    model = gel_model()
    gel, relaxed, n_bonds = bond_and_relax(res.structure, model, dev, args.seed, recs.recorder("relax"))
    hdf5.write(
        files["gel.h5"], gel, params={"input": str(args.output), "kn": model.kn}, results=relaxed.to_dict()
    )
    print(
        f"2 bonded and relaxed: {n_bonds} bonds, {relaxed.reason} after {relaxed.steps} steps, "
        f"max overlap {relaxed.state.max_overlap / (2 * R_S):.1e} d [{lap()}] -> {files['gel.h5']}"
    )
    opts = Options(device=dev, seed=args.seed, pore_points=size["pores"])
    report, methods = analyze(gel, "all", opts, label=Path(files["gel.h5"]).stem, keep=True)
    write_report(files["report.json"], report)
    paths = methods["straight_paths"]
    record_analysis(gel, recs.recorder("analysis", paths=paths, max_force_chains=10**6))
    sp = report["straight_paths"]
    print(
        f"3 analysis: z = {report['coordination']['mean']:.2f}, straight paths lambda = {sp['lambda']:.2f}, "
        f"pores a = {report['pore_sizes']['a']:.3f}, Voronoi k = {report['voronoi']['k_empirical']:.2f} "
        f"[{lap()}] -> {files['report.json']}"
    )
    rh, sheared = shear(gel, model, size, dev, args.seed, recs.recorder("shear", paths=paths))
    write_shear(files["shear.h5"], rh, sheared, model, files["gel.h5"])
    g = sheared.results
    print(
        f"4 shear: {size['cycles']} oscillations x {size['steps']} steps, "
        f"G'p = {g['G_prime_plateau']:.4g} Pa, G'' = {g['G_double_prime']:.3g} Pa (last oscillation) "
        f"[{lap()}] -> {files['shear.h5']}"
    )
    figs = plot_results([args.output, files["report.json"], files["shear.h5"]], plots)[0]
    figs += plot_report(report, plots)
    rrd = recs.merge()
    print(f"figures: {len(figs)} in {plots}/ (e.g. {figs[0].name})")
    if rrd is not None:
        print(f"recording: {rrd}; open it with: warpgel view {rrd}  (or: warpgel view {rrd} --web)")
    else:
        print("recording: none (--no-rerun, or rerun-sdk not installed: pip install rerun-sdk==0.41.0)")
    return 0


def record_analysis(structure, rec) -> None:
    """The analysed gel as one frame: particles, contact network and straight paths."""
    if rec is None:
        return
    from ..protocols.events import Event
    from ..viz import StructureView

    view = StructureView(structure)
    rec(
        Event(
            "analysis", "start", sim=view, message=f"{structure.n} particles, {len(rec.paths)} straight paths"
        )
    )
    rec(Event("analysis", "cycle", sim=view))
