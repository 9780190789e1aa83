"""The `warpgel` command. Verbs live in warpgel/commands/<verb>.py, each with register()."""

from __future__ import annotations

import argparse
import importlib
import sys

from ._version import __version__
from .errors import WarpgelError

# (module, parent verb or None). A module registers its parser(s) with register(subparsers).
COMMANDS = [
    ("info", None),
    ("demo", None),
    ("analyze", None),
    ("run", None),
    ("vem", "generate"),
    ("bd", "generate"),
    ("shear", None),
    ("compress", None),
    ("view", None),
    ("plot", None),
    ("export", None),
]


def add_common(p: argparse.ArgumentParser) -> None:
    """Options every command shares."""
    p.add_argument("--device", default="auto", help="cpu | cuda | auto (default: cuda when available)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="warpgel", description="Simulator for coagulated colloidal particle gels."
    )
    parser.add_argument("--version", action="version", version=f"warpgel {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    groups: dict[str, argparse._SubParsersAction] = {}
    for name, parent in COMMANDS:
        try:
            mod = importlib.import_module(f"warpgel.commands.{name}")
        except ModuleNotFoundError as e:
            if e.name == f"warpgel.commands.{name}":
                continue
            raise
        if parent is None:
            mod.register(sub)
        else:
            if parent not in groups:
                gp = sub.add_parser(parent, help=f"{parent} a structure")
                groups[parent] = gp.add_subparsers(dest="method", metavar="METHOD")
            mod.register(groups[parent])
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0 if args.command is None else 2
    try:
        return int(args.func(args) or 0)
    except WarpgelError as e:
        print(f"warpgel: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("warpgel: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
