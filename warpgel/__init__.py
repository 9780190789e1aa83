"""warpgel: GPU-ready simulator for coagulated colloidal particle gels (NVIDIA Warp)."""

from ._version import __version__
from .box import Box
from .errors import CapacityError, DivergenceError, FileFormatError, InputError, RunPaused, WarpgelError
from .structure import STRUCTURE, VOID, WALL, Structure


def __getattr__(name):
    # Lazy: importing warpgel must not compile kernels or touch a GPU.
    if name in ("Simulation", "ContactModel"):
        from . import engine

        return getattr(engine, name)
    if name == "DLVO":
        from .dlvo import DLVO

        return DLVO
    raise AttributeError(f"module 'warpgel' has no attribute {name!r}")


__all__ = [
    "STRUCTURE",
    "VOID",
    "WALL",
    "Box",
    "CapacityError",
    "ContactModel",
    "DivergenceError",
    "FileFormatError",
    "InputError",
    "RunPaused",
    "Simulation",
    "Structure",
    "WarpgelError",
    "__version__",
]
