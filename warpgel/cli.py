"""The `warpgel` command. Verbs live in warpgel/commands/<verb>.py, each with register().

What a user sees when something goes wrong (`main`):
- bad input (any WarpgelError, an unusable option, a file system refusal): one line
  `warpgel: error: ...` on stderr, exit 2; a paused run exits 3, Ctrl-C 130;
- a Python warning: one line `warpgel: warning: ...` (each text once), no source lines;
- numbers in messages as numbers (never `np.float64(-1.0)`), library errors translated;
- anything else is a bug in warpgel: its traceback, then one line asking for a report, exit 1.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import re
import sys
import traceback
import warnings

from ._version import __version__
from .errors import RunPaused, WarpgelError, plain

# (module, parent verb or None). A module registers its parser(s) with register(subparsers).
COMMANDS = [
    ("info", None),
    ("demo", None),
    ("analyze", None),
    ("run", None),
    ("relax", None),
    ("vem", "generate"),
    ("bd", "generate"),
    ("shear", None),
    ("compress", None),
    ("view", None),
    ("plot", None),
    ("export", None),
    ("sweep", None),
]


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors ("warpgel analyze: error: ... (see --help)")."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


def seed_arg(text: str) -> int:
    """argparse type of --seed: an integer in [0, SEED_MAX]."""
    from .params import SEED_MAX

    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seed must be an integer, got {text!r}") from None
    if not 0 <= v <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"--seed must lie in [0, {SEED_MAX}] (2**31 - 2), got {v}")
    return v


def add_common(p: argparse.ArgumentParser) -> None:
    """Options every command shares."""
    p.add_argument("--device", default="auto", help="cpu | cuda | auto (default: cuda when available)")
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed in [0, 2**31 - 2] (default 0)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="warpgel", description="Simulator for coagulated colloidal particle gels.")
    parser.add_argument("--version", action="version", version=f"warpgel {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    groups: dict[str, tuple] = {}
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
                groups[parent] = (gp, gp.add_subparsers(dest="method", metavar="METHOD"), [])
            mod.register(groups[parent][1])
            groups[parent][2].append(name)
    parser.groups = {k: (gp, names) for k, (gp, _, names) in groups.items()}
    return parser


# ---------------------------------------------------------------------- messages
def one_line(message) -> str:
    """A message on one line, numpy scalars as numbers, library text translated (errors.plain)."""
    return re.sub(r"\s*\n\s*", " ", plain(str(message))).strip()


def os_error(e: OSError) -> str:
    """An OSError (h5py's included) as '<file>: <reason>', without raw library text."""
    text = str(e)
    m = re.search(r"error message = '([^']*)'", text)  # h5py: "... errno = 28, error message = '...'"
    reason = m.group(1) if m else (e.strerror or re.sub(r"\s*\(.*\)\s*$", "", text) or type(e).__name__)
    name = e.filename or ""
    m = re.search(r"name = '([^']*)'", text)
    if not name and m:
        name = m.group(1)
    return f"{name}: {reason}" if name else reason


@contextlib.contextmanager
def one_line_warnings(stream=None):
    """Show every Python warning as one line "warpgel: warning: ..." (each text once)."""
    shown: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None):
        text = one_line(message)
        if text not in shown:
            shown.add(text)
            print(f"warpgel: warning: {text}", file=stream or sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def _no_command(parser, args) -> int:
    if args.command is None:
        parser.print_help()
        return 0
    gp, names = parser.groups.get(args.command, (None, []))
    if gp is not None:
        gp.print_help()
        print(f"warpgel {args.command}: error: choose one of {', '.join(names)}", file=sys.stderr)
    return 2


def main(argv=None) -> int:
    with one_line_warnings():
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            return _no_command(parser, args)
        try:
            return int(args.func(args) or 0)
        except RunPaused as e:
            print(f"paused: {one_line(e)}")
            return 3
        except WarpgelError as e:
            print(f"warpgel: error: {one_line(e)}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print("warpgel: interrupted", file=sys.stderr)
            return 130
        except OSError as e:  # the file system refused (disk full, permissions, a vanished file)
            print(f"warpgel: error: {one_line(os_error(e))}", file=sys.stderr)
            return 2
        except MemoryError:
            print("warpgel: error: out of memory: use a smaller system or fewer points", file=sys.stderr)
            return 2
        except Exception:
            traceback.print_exc()
            print(
                f"warpgel: internal error (a bug in warpgel {__version__}): please report it with the "
                "traceback above",
                file=sys.stderr,
            )
            return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
