"""`warpgel view FILE.rrd [...]`: open recordings in the Rerun viewer that rerun-sdk ships.

The viewer is the `rerun` program of the installed rerun-sdk wheel, run as
`python -m rerun FILE.rrd ...` (several files of one recording, e.g. a run and its resumed
parts `run.part2.rrd`, show as one recording). `--web` serves the web viewer instead and
prints its address (bound to 127.0.0.1 unless --bind says otherwise); `--dry-run` prints the
command without starting it.
"""

from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path

from ..errors import InputError

SUFFIXES = (".rrd", ".rbl")


def register(sub):
    from ..cli import add_common

    p = sub.add_parser("view", help="open Rerun recordings (.rrd) in the viewer rerun-sdk ships")
    p.add_argument("files", nargs="+", type=Path, metavar="FILE", help=".rrd recording (or .rbl blueprint)")
    p.add_argument("--web", action="store_true", help="serve the web viewer to a browser instead")
    p.add_argument("--port", type=int, default=None, help="web viewer port (default 9090)")
    p.add_argument(
        "--bind", default="127.0.0.1", help="address the web viewer listens on (default 127.0.0.1)"
    )
    p.add_argument("--dry-run", action="store_true", help="print the viewer command, do not start it")
    add_common(p)
    p.set_defaults(func=run)


def viewer_command(files, web: bool = False, port: int | None = None, bind: str = "127.0.0.1") -> list[str]:
    """The command line that opens `files` in the rerun-sdk viewer (web viewer with web=True)."""
    cmd = [sys.executable, "-m", "rerun", *(str(f) for f in files)]
    if web:
        cmd += ["--web-viewer", "--bind", bind]
        if port is not None:
            cmd += ["--web-viewer-port", str(port)]
    return cmd


def check_files(files) -> list[Path]:
    from ..io.paths import input_file

    out = []
    for f in map(Path, files):
        if not f.exists():
            raise InputError(f"{f}: no such file (record one with --rerun FILE.rrd)")
        input_file(f, "Rerun recording")
        if f.suffix.lower() not in SUFFIXES:
            raise InputError(f"{f}: not a Rerun recording (expected {' or '.join(SUFFIXES)})")
        out.append(f)
    return out


def run(args) -> int:
    import importlib.util

    files = check_files(args.files)
    if args.port is not None and not 0 < args.port < 65536:
        raise InputError(f"--port must be a TCP port (1..65535), got {args.port}")
    cmd = viewer_command(files, args.web, args.port, args.bind)
    if args.dry_run:
        print(shlex.join(cmd))
        return 0
    if importlib.util.find_spec("rerun") is None:
        raise InputError("the viewer needs rerun-sdk: pip install 'rerun-sdk>=0.41,<0.42'")
    if args.web:
        port = args.port or 9090
        print(f"serving the web viewer at http://{args.bind}:{port} (Ctrl-C stops it)", file=sys.stderr)
    return subprocess.call(cmd)
