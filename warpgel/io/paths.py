"""Input and output paths checked before anything runs: one-line InputErrors, never data loss.

Every command that writes calls `check_outputs(outputs, inputs)` once, before it reads much
or computes anything, with every file and folder it will write::

    check_outputs([Output(args.output, "-o", "json"), Output(args.table, "--table", "text"),
                   Output(args.plots, "--plots", "dir")], inputs=[*args.files])

An output is refused when:
- it is one of the inputs (the same file: symlinks and hard links followed), or two
  outputs are one file;
- it exists as something else: a folder where a file goes (or a file where a folder goes),
  or a file of another kind than the output's (an HDF5 run file where a JSON report would
  go, a text structure where an HDF5 file would go...; decided from the content);
- its folder cannot be written (the nearest existing folder is probed by creating and
  removing a temporary file there: root, /proc, read-only mounts are all caught), or its
  name is too long for the file system (with the temporary's extra characters).

Output kinds (`Output.kind`): "hdf5", "json", "csv" (a table: replaces only a file whose
first line is comma-separated), "text" (XYZ, LAMMPS data, trajectories: replaces any text),
"figure" (PNG, PDF, SVG), "rrd" (Rerun recording), "file" (replaces anything) and "dir".
`input_file` checks a file to be read (exists, not a folder, readable).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError

_KIND_NAMES = {
    "hdf5": "an HDF5 file",
    "json": "a JSON file",
    "png": "a PNG image",
    "pdf": "a PDF document",
    "svg": "an SVG image",
    "rrd": "a Rerun recording",
    "csv": "a CSV table",
    "text": "a text file",
    "binary": "a binary file",
}
# what an output of each kind may replace ("empty": a 0-byte file)
_REPLACES = {
    "hdf5": {"hdf5", "empty"},
    "json": {"json", "empty"},
    "text": {"text", "csv", "json", "svg", "empty"},
    "csv": {"csv", "empty"},
    "figure": {"png", "pdf", "svg", "empty"},
    "rrd": {"rrd", "empty"},
}
_EXPECTED = {"hdf5": "an HDF5 file", "json": "a JSON report", "text": "a text file", "csv": "a CSV table"}
_EXPECTED |= {"figure": "a figure", "rrd": "a Rerun recording"}
_TEMP_EXTRA = 14  # ".", ".XXXXXXXX.tmp" around the name of a temporary (io/atomic.py)


@dataclass(frozen=True)
class Output:
    """A file or folder a command will write: path, the option that names it, its kind."""

    path: Path | str | None
    flag: str = "-o"
    kind: str = "file"

    def __post_init__(self):
        if self.kind not in (*_REPLACES, "file", "dir"):
            raise ValueError(f"unknown output kind {self.kind!r}")


def kind_of(path) -> str:
    """The output kind a file name suggests (.h5 -> hdf5, .json, .csv, .rrd, .png/.pdf/.svg ->
    figure, anything else text)."""
    suffix = Path(path).suffix.lower()
    if suffix in (".h5", ".hdf5"):
        return "hdf5"
    if suffix in (".json", ".csv", ".rrd"):
        return suffix[1:]
    return "figure" if suffix in (".png", ".pdf", ".svg") else "text"


def sniff(path) -> str:
    """What an existing file holds, from its first bytes: a key of _KIND_NAMES or "empty"."""
    with open(path, "rb") as f:
        head = f.read(4096)
        if not head:
            return "empty"
        for offset in (0, 512, 1024, 2048):  # HDF5 superblock (after an optional user block)
            f.seek(offset)
            if f.read(8) == b"\x89HDF\r\n\x1a\n":
                return "hdf5"
    if head.startswith(b"\x89PNG\r\n\x1a\n"):
        return "png"
    if head.startswith(b"%PDF"):
        return "pdf"
    if head.startswith(b"RRF"):
        return "rrd"
    if b"\0" in head:
        return "binary"
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError as e:
        if e.start < len(head) - 4:  # not just a character cut at the end of the block
            return "binary"
        text = head[: e.start].decode("utf-8")
    s = text.lstrip()
    if s.startswith(("{", "[")):
        return "json"
    if s.startswith("<svg") or (s.startswith("<?xml") and "<svg" in s):
        return "svg"
    first = s.split("\n", 1)[0]
    return "csv" if "," in first and "\t" not in first else "text"


def path_arg(text: str) -> Path:
    """argparse type of a path option: a Path; the empty string is refused (not taken as '.')."""
    if not str(text).strip():
        raise argparse.ArgumentTypeError("empty path")
    if "\0" in text:
        raise argparse.ArgumentTypeError(f"{text!r}: a path cannot hold a NUL character")
    return Path(text)


def input_file(path, what: str = "file", flag: str = "") -> Path:
    """`path` as an existing, readable file (InputError otherwise)."""
    where = f"{flag} " if flag else ""
    if path is None or not str(path).strip():
        raise InputError(f"{where}empty path: give a {what}")
    p = Path(path)
    try:
        exists, folder = p.exists(), p.is_dir()
        if exists and not folder:
            with open(p, "rb"):
                pass
    except PermissionError:
        raise InputError(f"{where}{p}: cannot read it (permission denied)") from None
    except (OSError, ValueError) as e:
        raise InputError(f"{where}{p}: cannot read it ({_reason(e)})") from None
    if not exists:
        raise InputError(f"{where}{p}: no such file")
    if folder:
        raise InputError(f"{where}{p}: is a folder, not a {what}")
    return p


def _reason(e: Exception) -> str:
    return e.strerror if isinstance(e, OSError) and e.strerror else str(e)


def same_file(a, b) -> bool:
    """True when a and b name one file (symlinks and hard links followed)."""
    a, b = Path(a), Path(b)
    with contextlib.suppress(OSError, ValueError):
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    with contextlib.suppress(OSError, ValueError, RuntimeError):
        return a.resolve() == b.resolve()
    return os.path.abspath(a) == os.path.abspath(b)


def _nearest_folder(p: Path) -> Path:
    a = p.absolute()
    while not a.exists() and a != a.parent:
        a = a.parent
    return a


def _probe(folder: Path, label: str) -> None:
    """Create and remove a temporary file in `folder` (InputError if that is impossible)."""
    if not folder.is_dir():
        raise InputError(f"{label}: {folder} is a file, not a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".warpgel-probe.", suffix=".tmp", dir=folder)
    except OSError as e:
        raise InputError(f"{label}: cannot create files in {folder} ({_reason(e)})") from None
    os.close(fd)
    os.unlink(tmp)


def _check_name(p: Path, folder: Path, label: str) -> None:
    try:
        limit = os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        limit = 255
    size = len(os.fsencode(p.name))
    if size + _TEMP_EXTRA > limit:
        raise InputError(f"{label}: file name too long ({size} bytes, at most {limit - _TEMP_EXTRA})")


def _check_one(o: Output) -> Path:
    """One output on its own: existing kind, folder writable, name length."""
    raw = "" if o.path is None else str(o.path)
    if not raw.strip():
        raise InputError(f"{o.flag}: empty path: give a {'folder' if o.kind == 'dir' else 'file name'}")
    if "\0" in raw:
        raise InputError(f"{o.flag}: a path cannot hold a NUL character")
    p = Path(raw)
    label = f"{o.flag} {p}"
    try:
        if o.kind == "dir":
            if p.exists() and not p.is_dir():
                raise InputError(f"{label}: is a file, not a folder")
            _probe(_nearest_folder(p), label)
            return p
        if p.is_dir():
            raise InputError(f"{label}: is a folder: give a file name")
        if p.exists() and o.kind != "file":
            got = sniff(p)
            if got not in _REPLACES[o.kind]:
                raise InputError(
                    f"{label}: exists and is {_KIND_NAMES[got]}, not {_EXPECTED[o.kind]}: "
                    "refusing to replace it (remove it or choose another name)"
                )
        folder = _nearest_folder(p.parent if str(p.parent) else Path("."))
        _probe(folder, label)
        _check_name(p, folder, label)
    except PermissionError as e:
        raise InputError(f"{label}: {_reason(e)}") from None
    except OSError as e:
        raise InputError(f"{label}: cannot use this path ({_reason(e)})") from None
    return p


def check_outputs(outputs, inputs=()) -> list[Path]:
    """Refuse (one-line InputError) any output that would destroy an input, clash with another
    output, replace a file of another kind or cannot be written (module docstring).

    outputs: Output items (path None: not written, skipped); inputs: paths read (a checkpoint
    that a resumed run keeps writing is not listed among its outputs). Returns the paths.
    """
    outs = [o for o in outputs if o is not None and o.path is not None]
    protected = [Path(i) for i in inputs if i is not None and str(i).strip()]
    # destroying an input first: the most important refusal, named as such
    refuse_inputs([o for o in outs if str(o.path).strip() and "\0" not in str(o.path)], protected)
    checked = [(o, _check_one(o)) for o in outs]
    for k, (o, p) in enumerate(checked):
        for o2, p2 in checked[:k]:
            if same_file(p, p2):
                raise InputError(f"{o2.flag} and {o.flag} name the same file {p}: give two names")
    return [p for _, p in checked]


def refuse_inputs(outputs, inputs) -> None:
    """At write time, for outputs named only then (files inside an output folder), or where
    only some inputs count: refuse any output (a path or an Output) that is one of the inputs."""
    for o in outputs:
        path, label = (o.path, f"{o.flag} {o.path}") if isinstance(o, Output) else (o, str(o))
        for i in inputs:
            if path is not None and i is not None and same_file(path, i):
                raise InputError(f"{label}: is an input of this command ({i}): refusing to overwrite it")


__all__ = [
    "Output",
    "check_outputs",
    "input_file",
    "kind_of",
    "path_arg",
    "refuse_inputs",
    "same_file",
    "sniff",
]
