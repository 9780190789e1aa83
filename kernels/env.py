"""The WARPGEL_* environment settings (developer switches for before/after measurements),
read in one way: an integer setting must be a multiple of `step` in [lo, hi], a switch 0 or 1;
anything else raises `error` (the engine passes InputError) naming the variable."""

import os

import warp as wp

wp.set_module_options({"fuse_fp": False})  # (no kernels here; every kernels/ module says it)


def multiple(name: str, step: int, lo: int, hi: int, error=ValueError) -> int | None:
    """The value of integer setting `name` (None when unset or empty)."""
    v = os.environ.get(name, "").strip()
    if not v:
        return None
    n = int(v) if v.isdigit() else 0
    if not (lo <= n <= hi and n % step == 0):
        raise error(f"{name} must be a multiple of {step} in [{lo}, {hi}], got {v!r}")
    return n


def switch(name: str, default: bool, error=ValueError) -> bool:
    """The value of on/off setting `name`: "1" on, "0" off, unset or empty `default`."""
    v = os.environ.get(name, "").strip()
    if v not in ("", "0", "1"):
        raise error(f"{name} must be 0 or 1, got {v!r}")
    return default if v == "" else v == "1"
