"""`warpgel run pipeline.toml`: run a sequence of stages (warpgel/pipeline).

`--rerun FILE.rrd` records every stage that runs, one recording per stage (each stage has
its own simulation: its own steps, time, box and particles; docs/inspection.md), all merged
into FILE.rrd at the end (`warpgel view FILE.rrd` lists them). The stage recordings are
written to FILE.parts/ first; after a failed stage they stay there.
"""

from __future__ import annotations


def register(sub):
    from ..cli import add_common
    from ..io.paths import path_arg

    p = sub.add_parser(
        "run",
        help="run a TOML pipeline of stages (vem, bd, relax, bond, analyze), resuming finished ones",
        description="Run the stages of a TOML pipeline file; finished stages are skipped on a rerun.",
    )
    p.add_argument("pipeline", help="pipeline TOML file")
    p.add_argument(
        "--out-dir", type=path_arg, default=None, help="output folder (default: [pipeline] out_dir)"
    )
    p.add_argument("--restart", action="store_true", help="ignore finished stages and run everything")
    p.add_argument(
        "--rerun", default=None, metavar="FILE.rrd", help="record the stages that run (one recording each)"
    )
    add_common(p)
    from ._generator import one_line_warnings

    p.set_defaults(func=one_line_warnings(run))


def run(args) -> int:
    from ..device import resolve
    from ..io.paths import input_file
    from ..params import from_mapping
    from ..pipeline import Pipeline, PipelineTable

    pipe = Pipeline.from_toml(input_file(args.pipeline, "pipeline file"), out_dir=args.out_dir)
    resolve(args.device if args.device != "auto" else pipe.device)  # a bad device name: now
    if args.seed:
        pipe.seed = from_mapping(PipelineTable, {"seed": args.seed}, "--seed: ").seed
    stage_recorders, parts = (None, None) if not args.rerun else rerun_parts(pipe, args.rerun)
    m = pipe.run(
        progress=not args.no_progress,
        resume=not args.restart,
        device=None if args.device == "auto" else args.device,
        recorders=stage_recorders,
    )
    for idx, st in sorted(m["stages"].items(), key=lambda kv: int(kv[0])):
        tag = "skipped (done)" if st.get("skipped") else f"{st['wall_time_s']:.1f} s"
        print(f"stage {idx} {st['type']}: {tag} -> {st['output']}")
    if parts is not None:
        print(merge_parts(parts, args.rerun))
    return 0


def rerun_parts(pipe, path):
    """(recorders(spec) for Pipeline.run, the folder of the stage recordings)."""
    from pathlib import Path

    from ..errors import InputError
    from ..pipeline.recorders import RECORDERS

    path = Path(path)
    if path.suffix.lower() != ".rrd":
        raise InputError(f"--rerun takes a .rrd file name, got {path}")
    RECORDERS["rerun"](path=path)  # rerun-sdk present? (one-line error before any stage runs)
    parts = path.with_suffix(".parts")

    def stage_recorders(spec):
        tag = f"{spec.index:02d}_{spec.type}"
        part = parts / f"{tag}.rrd"
        part.unlink(missing_ok=True)
        name = f"{pipe.name} stage {spec.index}: {spec.type}"
        return [RECORDERS["rerun"](path=part, app_id=f"warpgel_{tag}", name=name)]

    parts.mkdir(parents=True, exist_ok=True)
    return stage_recorders, parts


def merge_parts(parts, path) -> str:
    """Merge the stage recordings into `path`; remove their folder. Returns a line to print."""
    import shutil

    from ..viz import merge_recordings

    files = sorted(parts.glob("*.rrd"))
    if not files:
        shutil.rmtree(parts, ignore_errors=True)
        return f"no stage ran with protocol events: {path} not written"
    merge_recordings(files, path)
    shutil.rmtree(parts, ignore_errors=True)
    names = ", ".join(f.stem for f in files)
    return f"recording ({len(files)} stages: {names}) -> {path}; open it with: warpgel view {path}"
