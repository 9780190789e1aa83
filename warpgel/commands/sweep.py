"""`warpgel sweep SWEEP.toml -o DIR` (many pipeline runs on Dask) and
`warpgel sweep collect DIR -o table.csv|table.parquet` (warpgel/sweep, docs/sweeps.md)."""

from __future__ import annotations

USAGE = (
    "warpgel sweep SWEEP.toml -o DIR [--scheduler ADDRESS] [--workers N] [--runs-per-gpu K]\n"
    "                     [--resume] [--set ADDRESS=VALUE ...] [--device D] [--seed S]\n"
    "       warpgel sweep collect DIR -o table.csv|table.parquet"
)
RUN_ONLY = ("scheduler", "workers", "runs_per_gpu", "resume", "set")


def register(sub):
    from ..cli import add_common

    p = sub.add_parser(
        "sweep",
        usage=USAGE,
        help="run a parameter sweep of a pipeline on Dask; `sweep collect` gathers its table",
        description="Run every combination of a sweep file's axes as one pipeline run (a Dask task "
        "each) into DIR/<run id>/, with a manifest DIR/sweep.json; `warpgel sweep collect DIR -o "
        "table.csv` gathers the /results scalars and the swept parameters, one row per run.",
    )
    p.add_argument(
        "target", nargs="+", metavar="SWEEP.toml | collect DIR", help="a sweep file, or collect DIR"
    )
    p.add_argument(
        "-o", "--out", required=True, help="sweep folder (run) or table file .csv/.parquet (collect)"
    )
    p.add_argument(
        "--scheduler", default=None, help="a running Dask scheduler: tcp://host:port or a scheduler file"
    )
    p.add_argument("--workers", type=int, default=None, help="CPU worker processes (default: the CPU cores)")
    p.add_argument(
        "--runs-per-gpu",
        type=int,
        default=None,
        help="runs at once on each GPU (default 1; with CUDA MPS on, 4-8 pay at N = 8000: docs/sweeps.md)",
    )
    p.add_argument("--resume", action="store_true", help="go on with a sweep in DIR: skip its finished runs")
    p.add_argument(
        "--set",
        action="append",
        default=None,
        metavar="ADDRESS=VALUE",
        help="fix a value for every run, e.g. --set vem.ns=200 (VALUE in TOML syntax; repeatable): "
        "it replaces the base pipeline's value and an axis over the same parameter",
    )
    add_common(p)
    p.set_defaults(seed=None)
    for a in p._actions:
        if a.dest == "seed":
            a.help = "base seed of the runs: the [pipeline] seed (an axis over seed overrides it)"
    from ._generator import one_line_warnings

    p.set_defaults(func=one_line_warnings(run))


def run(args) -> int:
    from ..errors import InputError

    if args.target[0] == "collect":
        if len(args.target) != 2:
            raise InputError("use: warpgel sweep collect DIR -o table.csv|table.parquet")
        given = [f"--{k.replace('_', '-')}" for k in RUN_ONLY if getattr(args, k) not in (None, False)]
        if given or args.seed is not None:
            raise InputError(f"{', '.join(given or ['--seed'])}: only for running a sweep, not for collect")
        return collect(args.target[1], args.out)
    if len(args.target) != 1:
        raise InputError(f"give one sweep file, got {len(args.target)}: {' '.join(args.target)}")
    return sweep(args)


def sweep(args) -> int:
    from ..params import from_mapping
    from ..pipeline import PipelineTable
    from ..sweep import Sweep, parse_set, run_sweep

    seed = None if args.seed is None else from_mapping(PipelineTable, {"seed": args.seed}, "--seed: ").seed
    sw = Sweep.from_toml(args.target[0], overrides=parse_set(args.set), seed=seed)
    m = run_sweep(
        sw,
        args.out,
        scheduler=args.scheduler,
        workers=args.workers,
        runs_per_gpu=args.runs_per_gpu,
        resume=args.resume,
        device=None if args.device == "auto" else args.device,
        progress=not args.no_progress,
    )
    c = m["counts"]
    print(
        f"{sw.name}: {len(m['runs'])} runs: {c['done']} done, {c['failed']} failed -> {args.out}/sweep.json"
    )
    for r in m["runs"]:
        if r["status"] == "failed":
            print(f"  run {r['index']} ({r['id']}) failed: {r.get('error')}")
    return 1 if c["failed"] or c["pending"] else 0


def collect(folder: str, out: str) -> int:
    from ..sweep import collect_rows, write_table

    table = collect_rows(folder)
    write_table(out, table)
    print(f"{len(table)} runs -> {out}")
    return 0
