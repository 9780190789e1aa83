"""What `warpgel shear` and `warpgel compress` share: the structure argument, the options
generated from the protocol's schema (commands/_generator.py), checks before anything runs,
run / pause (exit 3) / resume, and the result file."""

from __future__ import annotations

from pathlib import Path

# option groups of every mechanical test's --help (the test's own groups follow)
COMMON_GROUPS = {
    "input and preparation (thesis sec. 8.2.2)": (
        "diameter",
        "prepare",
        "eps",
        "prepare_overlap",
        "prepare_steps",
    ),
    "contact model (thesis Table 8.1)": (
        "kn",
        "ks",
        "bond_normal_strength",
        "bond_shear_strength",
        "damping",
        "friction",
        "density",
    ),
}


def add_test_options(p, cls, groups: dict, func) -> None:
    """IN, -o, --box, the schema's options and the shared generator options."""
    from ._generator import add_options, one_line_warnings

    p.add_argument(
        "input",
        nargs="?",
        default=None,
        metavar="IN",
        help="structure: run file (.h5) or .xyz, .x/.y/.z, .txyz, .extxyz (not needed with --resume)",
    )
    p.add_argument("-o", "--output", type=Path, default=None, help=f"output HDF5 file (e.g. {cls.name}.h5)")
    p.add_argument(
        "--box",
        type=float,
        nargs=3,
        default=None,
        metavar=("LX", "LY", "LZ"),
        help="box edges [m] of a text input without one",
    )
    add_options(p, cls, groups, cls.name)
    p.set_defaults(func=one_line_warnings(func))


def _parameters(args, cls, tables: tuple) -> dict:
    from ._generator import layers

    kw = layers(args, cls, cls.name, tables)
    if args.input is not None:
        kw["input"] = args.input
    if args.box is not None:
        kw["box"] = list(args.box)
    return kw


def _changes(cls):
    from ._generator import given

    def changes(args) -> dict:
        return {k: v for k, v in given(args, cls).items() if k not in ("device", "seed")}

    return changes


def execute_test(args, cls, tables: tuple):
    """Run or resume the test; returns (output path, results), or None when paused. Every
    check on the command line and the parameters comes before the run starts, and nothing
    is written on bad input."""
    from ..errors import InputError
    from ._generator import execute

    if args.resume is None:
        if args.input is None:
            raise InputError(f"give the structure to test (warpgel {cls.name} IN -o OUT.h5)")
        if args.output is None:
            raise InputError(f"give an output file with -o (e.g. -o {cls.name}.h5)")
        out = args.output
    else:
        if args.input is not None:
            raise InputError("--resume continues the checkpoint's own structure: give no IN")
        out = args.output or Path(args.resume).with_name(Path(args.resume).stem + "_final.h5")
    if out.is_dir():
        raise InputError(f"{out}: is a folder, give an output file")
    if not out.resolve().parent.is_dir():
        raise InputError(f"{out}: its folder does not exist")
    res = execute(args, cls, lambda a: cls(**_parameters(a, cls, tables)), _changes(cls))
    if res is None:
        return None
    return res.write(out), res.results
