"""Thesis Tables 8.2 / 8.3, Figs. 8.4 and 8.6 regenerated from scratch in one command.

    python studies/ch8_table.py --out DIR [--n 1000] [--device cpu] [--jobs 2]
                                [--structures DIR] [--steps-per-cycle N] [--cycles K]

1. Structures: every thesis structure of ch. 8 (VEM N_V = 1000 ... 16000 at N_S = 8000,
   seeds 1, 2; BD Psi0 = 0, 12, 13, 14, 15 mV, seeds 0, 1), made by studies/ch8_structures.py
   into DIR/structures unless a file `vem_<NV>_s<seed>.h5` / `bd_<psi>_s<seed>.h5` is already
   there or in --structures. `--n` scales the table down (N_S and N_V by n / 8000: the
   CPU fallback of issue 14 runs it at N = 1000).
2. Per structure, in `--jobs` processes side by side: the preparation of sec. 8.2.2 and the
   oscillatory shear at kn = 100 N/m (warpgel.protocols.OscillatoryShear, Table 8.1) ->
   DIR/shear/<stem>.h5; the characterization of Table 8.2 of the prepared ("relaxed")
   sample: pore-size width a (eq. 8.4) and straight-path lambda (eq. 8.5) ->
   DIR/reports/<stem>.json (warpgel.analysis.report).
3. Calibration (Fig. 8.4): the most homogeneous and most heterogeneous BD structures (0 and
   15 mV) also at kn = 50 and 150 N/m -> DIR/shear/<stem>_kn<kn>.h5; the HE/HO ratio of G'p.
   `--extra FILE ...`: further structures (e.g. a 0 mV structure coagulated longer), sheared
   and characterized the same way, each its own row.
4. DIR/table.md and DIR/table.csv (Tables 8.2 + 8.3 side by side with the thesis values),
   DIR/fig_8_6.png, DIR/fig_8_4.png (warpgel.viz), the fit of eq. 8.6 and DIR/summary.json.

Every step skips what its output file already holds, so an interrupted study continues.
G'p is reported from the three stress estimators of docs/mechanics.md: the sample Love
average (stress_source "sample", the R -> infinity limit of the measurement spheres, no
sampling error: the table's G'p and the one the figures and fits use), the plate force,
and the thesis' five measurement spheres.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

NS = 8000
VEM_NV = (1000, 2000, 4000, 8000, 13000, 16000)
BD_PSI = (0, 12, 13, 14, 15)
VEM_SEEDS, BD_SEEDS = (1, 2), (0, 1)
CALIBRATION_KN = (50.0, 150.0)
# thesis Table 8.2 (a, R2_a, lambda, R2_lambda) and Table 8.3 (G'p, its +- in MPa)
TABLE_8_2 = {
    ("vem", 1000): (0.6048, 0.997, 1.20, 1.0),
    ("vem", 2000): (0.5303, 0.999, 1.14, 1.0),
    ("vem", 4000): (0.4720, 0.999, 1.09, 1.0),
    ("vem", 8000): (0.4309, 0.999, 1.10, 1.0),
    ("vem", 13000): (0.4105, 0.998, 1.21, 1.0),
    ("vem", 16000): (0.4007, 0.999, 1.19, 1.0),
    ("bd", 0): (0.3752, 0.9987, 1.55, 1.0),
    ("bd", 12): (0.4053, 0.9994, 1.35, 1.0),
    ("bd", 13): (0.4127, 0.9996, 1.31, 1.0),
    ("bd", 14): (0.4736, 0.9996, 1.16, 1.0),
    ("bd", 15): (0.5377, 0.9972, 1.18, 1.0),
}
TABLE_8_3 = {
    ("vem", 1000): (1.73, 0.383),
    ("vem", 2000): (1.83, 0.136),
    ("vem", 4000): (1.62, 0.190),
    ("vem", 8000): (1.32, 0.237),
    ("vem", 13000): (1.32, 0.267),
    ("vem", 16000): (1.17, 0.231),
    ("bd", 0): (0.480, 0.049),
    ("bd", 12): (1.19, 0.141),
    ("bd", 13): (1.05, 0.124),
    ("bd", 14): (1.46, 0.120),
    ("bd", 15): (1.62, 0.213),
}
THESIS_HE_HO = 3.3774
THESIS_EQ86 = {"a0": 0.373, "a0_err": 0.001, "beta": 0.207, "beta_err": 0.033}


def structure_jobs(n: int) -> list[tuple[str, int, str]]:
    """(family, thesis value, ch8_structures job) of every thesis structure at size n."""
    out = []
    for nv in VEM_NV:
        scaled = round(nv * n / NS)
        out += [("vem", nv, f"vem:{scaled}:{s}") for s in VEM_SEEDS]
    out += [("bd", psi, f"bd:{psi}:{s}") for psi in BD_PSI for s in BD_SEEDS]
    return out


def job_file(job: str) -> str:
    kind, value, seed = job.split(":")
    return f"{kind}_{value}_s{seed}.h5"


def _generate(job: str, out: str, device: str, n: int) -> str:
    sys.path.insert(0, str(Path(__file__).parent))
    import ch8_structures

    return str(ch8_structures.run_job(job, Path(out), device, n))


def safe_task(task: dict) -> dict:
    """shear_task, with a failure reported as the row's "error" (the other runs go on)."""
    try:
        return shear_task(task)
    except Exception as e:  # noqa: BLE001 - a study reports every failure and continues
        return {**task, "error": f"{type(e).__name__}: {e}"}


def shear_task(task: dict) -> dict:
    """Prepare and shear one structure (and characterize it at kn = 100); returns its row."""
    from warpgel.analysis import report as rep
    from warpgel.io import hdf5
    from warpgel.protocols import OscillatoryShear

    out, rpath = Path(task["output"]), Path(task["report"])
    if not out.exists():
        kw = {k: task[k] for k in ("cycles", "steps_per_cycle", "samples_per_cycle", "device")}
        proto = OscillatoryShear(
            input=task["input"], prepare=True, kn=task["kn"], stress_source="sample", **kw
        )
        res = proto.run()
        res.write(out)
    d = hdf5.read(out)
    if task["characterize"] and not rpath.exists():
        opts = rep.Options(device=task["device"], seed=0)
        rep.write_report(
            rpath, rep.analyze(d["structure"], "straight_paths,pore_sizes", opts, label=task["input"])
        )
    r = d["results"]
    row = {k: task[k] for k in ("family", "value", "seed", "kn", "input")}
    row.update({k: float(r[k]) for k in GP_KEYS + EXTRA_KEYS})
    row["shear_file"] = str(out)
    if rpath.exists():
        report = json.loads(rpath.read_text())
        ps, sp = report["pore_sizes"], report["straight_paths"]
        row.update(a=ps["a"], r2_a=ps["r2"], lam=sp["lambda"], r2_lam=sp["r2"], report=str(rpath))
    return row


GP_KEYS = ["G_prime_plateau", "G_prime_plateau_plate", "G_prime_plateau_spheres"]  # sample first
EXTRA_KEYS = ["G_double_prime", "G_prime", "density_scaling", "h", "max_strain"]
EXTRA_KEYS += ["n_sample", "n_plate", "wall_time", "wall_time_setup", "steps"]


def tasks_for(files: dict, args, out: Path) -> list[dict]:
    """One shear task per structure at kn = 100, plus the Fig. 8.4 calibration runs."""
    (out / "shear").mkdir(parents=True, exist_ok=True)
    (out / "reports").mkdir(parents=True, exist_ok=True)
    base = {"cycles": args.cycles, "steps_per_cycle": args.steps_per_cycle, "device": args.device}
    base["samples_per_cycle"] = args.samples_per_cycle
    tasks = []
    ends = (min(BD_PSI), max(BD_PSI))
    for (family, value, seed), path in sorted(files.items()):
        stem = Path(path).stem
        kns = [100.0] + (list(CALIBRATION_KN) if family == "bd" and value in ends else [])
        for kn in kns:
            sfx = "" if kn == 100.0 else f"_kn{kn:g}"
            tasks.append(
                {
                    **base,
                    "family": family,
                    "value": value,
                    "seed": seed,
                    "kn": kn,
                    "input": str(path),
                    "output": str(out / "shear" / f"{stem}{sfx}.h5"),
                    "report": str(out / "reports" / f"{stem}.json"),
                    "characterize": kn == 100.0,
                }
            )
    return tasks


def find_structures(args, out: Path) -> dict:
    """(family, thesis value, seed) -> structure file, generating the missing ones if asked."""
    dirs = [Path(d) for d in args.structures] + [out / "structures"]
    files, missing = {}, []
    for family, value, job in structure_jobs(args.n):
        seed = int(job.split(":")[2])
        found = [d / job_file(job) for d in dirs if (d / job_file(job)).exists()]
        if found:
            files[(family, value, seed)] = found[0]
        else:
            missing.append((family, value, seed, job))
    if missing and args.generate:
        (out / "structures").mkdir(parents=True, exist_ok=True)
        with ProcessPoolExecutor(args.jobs, mp_context=get_context("spawn")) as pool:
            futs = {
                (f, v, s): pool.submit(_generate, job, str(out / "structures"), args.device, args.n)
                for f, v, s, job in missing
            }
            files.update({k: Path(fut.result()) for k, fut in futs.items()})
    elif missing:
        print(f"not found (run with --generate to make them): {', '.join(m[3] for m in missing)}", flush=True)
    return files


def main(argv=None) -> int:
    sys.path.insert(0, str(Path(__file__).parent))
    from ch8_summary import summarize

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--structures", nargs="*", default=[], help="folders holding existing structure files")
    ap.add_argument("--generate", action="store_true", help="make the structures that are not found")
    ap.add_argument("--n", type=int, default=NS, help="N_S (VEM) / N (BD); default 8000 (thesis)")
    ap.add_argument("--device", default="auto")
    ap.add_argument("--jobs", type=int, default=1, help="runs side by side (processes)")
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--steps-per-cycle", type=int, default=40_000)
    ap.add_argument("--samples-per-cycle", type=int, default=64)
    ap.add_argument("--extra", nargs="*", default=[], help="more structure files, each its own table row")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    files = find_structures(args, args.out)
    files.update({("extra", Path(p).stem, 0): Path(p) for p in args.extra})
    tasks = tasks_for(files, args, args.out)
    print(f"{len(files)} structures, {len(tasks)} shear runs", flush=True)
    with ProcessPoolExecutor(max(1, args.jobs), mp_context=get_context("spawn")) as pool:
        rows = []
        for row in pool.map(safe_task, tasks):
            name = f"{Path(row['input']).stem} kn={row['kn']:g}"
            if "error" in row:
                print(f"{name}: FAILED {row['error']}", flush=True)
            else:
                print(f"{name}: G'p = {row['G_prime_plateau'] / 1e6:.4g} MPa", flush=True)
            rows.append(row)
    summarize(rows, args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
