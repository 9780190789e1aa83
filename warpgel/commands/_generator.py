"""What `warpgel generate vem` and `warpgel generate bd` share: options generated from the
protocol's schema, presets, config files, checkpoints, pause (exit 3) and resume.

Parameters come from, lowest to highest precedence: the schema defaults, `--preset NAME`
(warpgel/presets), `--config FILE` (the protocol's table of a TOML file, or its top level),
then the options given on the command line (`--seed` and `--device` included). Every
source is checked by the same schema: unknown keys and wrong types are one-line errors.
"""

from __future__ import annotations

from pathlib import Path

from .. import params as schema
from ..errors import InputError


def add_options(p, cls, groups: dict, protocol: str) -> None:
    """The schema's options plus the generator options every protocol shares."""
    from ..cli import add_common

    schema.add_arguments(p, cls.Params, groups)
    g = p.add_argument_group("run")
    g.add_argument(
        "--preset", default=None, help=f"parameter preset shipped with warpgel ({_presets(protocol)})"
    )
    g.add_argument("--config", default=None, help="TOML file of parameters (the same names as the options)")
    g.add_argument(
        "--resume", default=None, help="continue the run of this checkpoint (options given: changes)"
    )
    g.add_argument(
        "--wall-limit", default=None, metavar="S", help="checkpoint and stop (exit 3) after this many seconds"
    )
    g.add_argument(
        "--rerun", default=None, metavar="FILE.rrd", help="also record the run for the Rerun viewer"
    )
    add_common(p)
    p.set_defaults(seed=None, device=None)  # given or not: config and presets hold their own


def one_line_warnings(func):
    """Run a command with DeprecatedNameWarning shown as one line each (params)."""

    def wrapped(args):
        with schema.one_line_deprecations():
            return func(args)

    return wrapped


def _presets(protocol: str) -> str:
    from .. import presets

    return ", ".join(presets.names(protocol)) or "none"


def read_config(path, tables: tuple) -> dict:
    """A config file's parameter table: the first of `tables` present, else the top level."""
    from ..io.toml import read_toml

    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a folder, not a config file")
    cfg = read_toml(path)
    for key in tables:
        if key in cfg:
            if not isinstance(cfg[key], dict):
                raise InputError(f"{path}: [{key}] must be a table, got {schema.describe(cfg[key])}")
            return dict(cfg[key])
    return cfg


def given(args, cls) -> dict:
    """The parameters given on the command line (with --seed / --device)."""
    out = schema.from_args(cls.Params, args)
    for k in ("seed", "device"):
        if getattr(args, k, None) is not None:
            out[k] = getattr(args, k)
    return out


def layers(args, cls, protocol: str, tables: tuple, normalise=lambda d: d) -> dict:
    """Defaults < preset < config < options, merged (exclusive pairs and tables honoured)."""
    from .. import presets

    where = f"{args.config}: " if args.config else ""
    config = normalise(read_config(args.config, tables)) if args.config else {}
    config = schema.resolve_names(cls.Params, config, where)
    cli = normalise(given(args, cls))
    if args.preset is None:
        return schema.layer(cls.Params, config, cli)
    preset = presets.load(protocol, args.preset)
    defaults = {f.name: schema.default(f) for f, *_ in schema.fields(cls.Params)}
    rest = schema.layer(cls.Params, config, cli)
    base = normalise(preset.values({**defaults, **rest}))
    return schema.layer(cls.Params, base, config, cli)


def wall_limit(args) -> float | None:
    if args.wall_limit is None:
        return None
    try:
        return float(args.wall_limit)
    except ValueError:
        raise InputError(f"--wall-limit must be a number of seconds, got {args.wall_limit!r}") from None


def recorders(args) -> list:
    if not args.rerun:
        return []
    from ..pipeline.recorders import RECORDERS

    return [RECORDERS["rerun"](path=args.rerun, every=1)]


def check_paths(args, proto, output) -> None:
    """Every file the run reads or writes, checked before it starts (io/paths.py): -o, the
    checkpoint, the recording; --config and --resume as inputs."""
    from ..io.paths import Output, check_outputs, input_file

    inputs = []
    if args.config:
        inputs.append(input_file(args.config, "config file", "--config"))
    outs = [Output(output, "-o", "hdf5"), Output(args.rerun, "--rerun", "rrd")]
    if args.resume is not None:
        inputs.append(input_file(args.resume, "checkpoint file", "--resume"))
        ck = getattr(args, "checkpoint", None)  # a new checkpoint file given with the resume
        if ck and not same_file(ck, args.resume):
            outs.append(Output(ck, "--checkpoint", "hdf5"))
    elif proto is not None:
        outs.append(Output(getattr(proto.config, "checkpoint", None), "--checkpoint", "hdf5"))
    check_outputs(outs, inputs)


def same_file(a, b) -> bool:
    from ..io.paths import same_file as same

    return same(a, b)


def execute(args, cls, build, changes, output=None, announce: str | None = None):
    """Run (or resume) the protocol; returns its Result, or None when paused (exit 3 then).
    Every path is checked first (check_paths); `announce` is printed just before the run."""
    from ..errors import RunPaused

    progress = not args.no_progress
    if args.resume is not None and (args.config or args.preset):
        raise InputError("--resume takes the parameters of the checkpoint: give changes as options")
    proto = build(args) if args.resume is None else None
    check_paths(args, proto, output)
    recs = recorders(args)
    try:
        if announce:
            print(announce)
        if args.resume is not None:
            return cls.resume(
                args.resume,
                progress=progress,
                wall_limit_s=wall_limit(args),
                device=args.device,
                recorders=recs,
                **changes(args),
            )
        for r in recs:
            proto.subscribe(r)
        return proto.run(progress=progress, wall_limit_s=wall_limit(args))
    except RunPaused as e:
        print(f"paused: {e}")
        return None
    finally:
        for r in recs:
            r.close()
