"""Warp initialisation and device choice ("auto" picks CUDA when present).

Warp's native library prints "Warp CUDA warning: Could not find or load the NVIDIA CUDA
driver" on a machine without a driver, whatever device a command asked for. `init` keeps
what Warp writes to stderr while it starts: lines about CUDA are shown only as the reason
of a CUDA request that fails (`resolve("cuda")`), any other line is passed on.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile

import warp as wp

from .errors import InputError

_initialised = False
_cuda_notes: list[str] = []  # what Warp said about CUDA while initialising


@contextlib.contextmanager
def _stderr_kept(lines: list[str]):
    """Collect what native code writes to file descriptor 2 while the block runs."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no real descriptor 2: nothing to catch
        yield
        return
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(sink.read().decode("utf-8", "replace").splitlines())


def init() -> None:
    """Initialise Warp once, quietly, with a persistent kernel cache (WARP_CACHE_PATH)."""
    global _initialised
    if _initialised:
        return
    wp.config.log_level = wp.LOG_WARNING
    cache = os.environ.get("WARP_CACHE_PATH")
    if cache:
        wp.config.kernel_cache_dir = cache
    said: list[str] = []
    with _stderr_kept(said):
        wp.init()
    _initialised = True
    for line in said:
        if "CUDA" in line:
            _cuda_notes.append(line.strip())
        elif line.strip():
            print(line, file=sys.stderr)


def cuda_note() -> str:
    """Why CUDA is unavailable, in Warp's words ("" if it said nothing)."""
    init()
    for prefix in ("Warp CUDA warning: ", "Warp CUDA error: "):
        for line in _cuda_notes:
            if line.startswith(prefix):
                return line[len(prefix) :].strip()
    return _cuda_notes[0] if _cuda_notes else ""


def resolve(device: str | None = "auto") -> str:
    """Map "auto" | "cpu" | "cuda" | "cuda:N" to a Warp device name, with a clear error."""
    init()
    name = "auto" if device is None else str(device)
    if name == "auto":
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    if name == "cpu":
        return "cpu"
    if name.startswith("cuda"):
        if not wp.is_cuda_available():
            why = cuda_note()
            raise InputError(
                f"device {name!r} requested but no CUDA device is available{f' ({why})' if why else ''}"
            )
        if name != "cuda" and name not in {d.alias for d in wp.get_cuda_devices()}:
            have = ", ".join(d.alias for d in wp.get_cuda_devices())
            raise InputError(f"unknown device {name!r}: this machine has {have}")
        return "cuda:0" if name == "cuda" else name
    raise InputError(f"unknown device {name!r}: use auto, cpu or cuda")


def describe(device: str) -> str:
    """Human-readable device name, e.g. 'cpu' or 'cuda:0 (NVIDIA H100 80GB HBM3)'."""
    init()
    d = wp.get_device(device)
    return d.alias if d.is_cpu else f"{d.alias} ({d.name})"
