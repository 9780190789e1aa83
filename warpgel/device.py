"""Warp initialisation and device choice ("auto" picks CUDA when present)."""

from __future__ import annotations

import os

import warp as wp

from .errors import InputError

_initialised = False


def init() -> None:
    """Initialise Warp once, quietly, with a persistent kernel cache (WARP_CACHE_PATH)."""
    global _initialised
    if _initialised:
        return
    wp.config.log_level = wp.LOG_WARNING
    cache = os.environ.get("WARP_CACHE_PATH")
    if cache:
        wp.config.kernel_cache_dir = cache
    wp.init()
    _initialised = True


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
            raise InputError(f"device {name!r} requested but no CUDA device is available")
        return "cuda:0" if name == "cuda" else name
    raise InputError(f"unknown device {name!r}: use auto, cpu or cuda")


def describe(device: str) -> str:
    """Human-readable device name, e.g. 'cpu' or 'cuda:0 (NVIDIA H100 80GB HBM3)'."""
    init()
    d = wp.get_device(device)
    return d.alias if d.is_cpu else f"{d.alias} ({d.name})"
