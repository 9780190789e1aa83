"""Aggregate throughput of a sweep (runs per hour) against the runs per card K or the CPU
worker count: the 16-run void-expansion sweep of examples/sweeps/vem16_throughput.toml.

    python benchmarks/sweep_throughput.py --runs-per-gpu 1 2 4 8 --json sweep.json      # GPUs
    python benchmarks/sweep_throughput.py --device cpu --workers 1 2 \\
        --set vem.ns=100 --set vem.r_v0=1.25e-8 --json sweep_cpu.json                    # CPU

Each setting runs the whole sweep into its own folder OUT/<setting> on a new LocalCluster.
Its wall time counts from the submission of the first run to the end of the last (cluster
start-up is printed apart); a warm-up run first fills the Warp kernel cache, so no setting
pays for compiling. Printed and written per setting: runs, wall time, runs per hour, mean
run time, the workers and cards the runs used; and whether the result tables of the settings
agree (same seeds and parameters: the same numbers on one device type).

`--budget S` stops after S seconds (Ctrl-C semantics: finished runs stay, a VEM run resumes
from its checkpoint) and exits 3; the same command with `--resume` goes on where it stopped,
adding up the wall time of the pieces, so a long measurement fits calls of limited length.
"""

from __future__ import annotations

import argparse
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Columns that differ between settings of the same sweep without any result differing: where and
# how fast a run went, and how a run cut by --budget was split (a resumed VEM run captures its
# CUDA graphs again, so graph_captures and uncaptured_steps count the pieces).
VARYING = (
    "wall_time_s", "device", "device_id", "worker", "error", "id",
    "wall_time_growth_s", "steps_per_s", "graph_captures", "uncaptured_steps",
)  # fmt: skip
STATE = "bench_state.json"


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sweep", default=str(ROOT / "examples/sweeps/vem16_throughput.toml"))
    p.add_argument("--device", default="auto", help="auto | cuda | cpu")
    p.add_argument("--runs-per-gpu", type=int, nargs="+", default=[1, 2, 4, 8], help="K values (GPU)")
    p.add_argument("--workers", type=int, nargs="+", default=None, help="CPU worker counts (--device cpu)")
    p.add_argument("--set", action="append", default=[], help="base pipeline overrides, as for warpgel sweep")
    p.add_argument("--out", default="sweep_bench", help="folder of the sweeps")
    p.add_argument("--json", default=None, help="write the measurements here")
    p.add_argument("--budget", type=float, default=None, help="stop after this many seconds (exit 3)")
    p.add_argument("--resume", action="store_true", help="go on after an earlier --budget call")
    p.add_argument("--no-warmup", action="store_true")
    p.add_argument("--compare", default=None, help="a JSON of an earlier call (e.g. one GPU): same tables?")
    return p.parse_args(argv)


def warm_up(device: str) -> None:
    """One tiny VEM run in its own process: compiles the kernels into WARP_CACHE_PATH."""
    out = Path("/tmp/warpgel_warmup.h5")
    cmd = [sys.executable, "-m", "warpgel", "generate", "vem", "--ns", "100", "--n", "0.5"]
    t0 = time.perf_counter()
    cmd += ["--device", device, "-o", str(out), "--no-progress"]
    subprocess.run(cmd, check=True, capture_output=True)
    out.unlink(missing_ok=True)
    print(f"warm-up (kernel cache) {time.perf_counter() - t0:.1f} s", flush=True)


class OutOfTime(KeyboardInterrupt):
    """--budget ran out (a KeyboardInterrupt, so the sweep stops as on Ctrl-C)."""


def one_setting(args, label: str, workers=None, k=None) -> dict:
    from warpgel.sweep import Sweep, collect_rows, parse_set, run_sweep
    from warpgel.sweep import cluster as cl

    sweep = Sweep.from_toml(args.sweep, overrides=parse_set(args.set))
    folder = Path(args.out) / label
    state = _load(folder / STATE) if args.resume else None
    if state is None:
        shutil.rmtree(folder, ignore_errors=True)
        state = {"wall_s": 0.0, "startup_s": 0.0, "pieces": 0}
    if state.get("complete"):
        return state["row"]
    slots, run_device = cl.local_plan(None if args.device == "auto" else args.device, workers, k)
    t0 = time.perf_counter()
    stopped = False
    try:
        with cl.local_client(slots) as client:
            state["startup_s"] += time.perf_counter() - t0
            t1 = time.perf_counter()
            try:
                m = run_sweep(sweep, folder, client=client, device=run_device, resume=True)
            except OutOfTime:
                stopped = True
            state["wall_s"] += time.perf_counter() - t1
    finally:
        state["pieces"] += 1
        folder.mkdir(parents=True, exist_ok=True)
        (folder / STATE).write_text(json.dumps(state, indent=1))
    if stopped:
        raise OutOfTime
    runs = m["runs"]
    done = [r for r in runs if r["status"] == "done"]
    row = {
        "setting": label,
        "workers": len(slots),
        "cards": sorted({s.gpu for s in slots if s.gpu is not None}),
        "runs": len(runs),
        "done": len(done),
        "wall_s": state["wall_s"],
        "pieces": state["pieces"],
        "startup_s": state["startup_s"],
        "runs_per_hour": 3600.0 * len(done) / state["wall_s"],
        "mean_run_s": sum(r["wall_time_s"] for r in done) / max(1, len(done)),
        "device": sorted({str((r.get("device") or {}).get("name")) for r in done}),
        "device_ids_used": sorted({str((r.get("device") or {}).get("id")) for r in done}),
        "workers_used": sorted({str((r.get("worker") or {}).get("name")) for r in done}),
        "failed": [(r["index"], r.get("error")) for r in runs if r["status"] != "done"],
        "table": comparable(collect_rows(folder)),
    }
    state.update(complete=True, row=row)
    (folder / STATE).write_text(json.dumps(state, indent=1, default=str))
    return row


def comparable(table: list[dict]) -> list[dict]:
    """The results table without its VARYING columns: what two settings must agree on."""
    return [{c: v for c, v in row.items() if c not in VARYING} for row in table]


def _load(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def main(argv=None) -> int:
    args = parse(argv)
    if args.budget:

        def out_of_time(*_):
            raise OutOfTime

        signal.signal(signal.SIGALRM, out_of_time)
        signal.alarm(max(1, int(args.budget)))
    if not args.no_warmup:
        warm_up("cpu" if args.device == "cpu" else "cuda")
    if args.device == "cpu":
        settings = [(f"cpu_workers{n}", {"workers": n}) for n in (args.workers or [1, 2])]
    else:
        settings = [(f"gpu_k{k}", {"k": k}) for k in args.runs_per_gpu]
    rows = []
    for label, kw in settings:
        try:
            row = one_setting(args, label, **kw)
        except OutOfTime:
            print(f"{label}: budget of {args.budget} s spent: run again with --resume", flush=True)
            return 3
        rows.append(row)
        r = row
        print(
            f"{label}: {r['done']}/{r['runs']} runs in {r['wall_s']:.1f} s ({r['pieces']} piece(s), "
            f"start-up {r['startup_s']:.1f} s) {r['runs_per_hour']:.1f} runs/h, mean run "
            f"{r['mean_run_s']:.1f} s, workers {r['workers']}, cards {r['device_ids_used']} "
            f"({', '.join(r['device'])})",
            flush=True,
        )
        if args.json:
            _dump(args.json, rows)
    signal.alarm(0)
    same = all(comparable(r["table"]) == comparable(rows[0]["table"]) for r in rows)
    print(f"result tables identical across settings: {same}")
    other = None
    if args.compare:
        theirs = json.loads(Path(args.compare).read_text())["settings"][0]["table"]
        other = comparable(theirs) == comparable(rows[0]["table"])
        print(f"result table identical to {args.compare}: {other}")
    if args.json:
        _dump(args.json, rows, same, other)
    return 0


def _dump(path, rows, same=None, other=None) -> None:
    out = {"settings": rows, "tables_identical": same, "identical_to_compare": other}
    Path(path).write_text(json.dumps(out, indent=1, default=str))


if __name__ == "__main__":
    sys.exit(main())
