"""Protocols: Python loops over engine steps (VEM, relaxation, Brownian coagulation, ...)."""

from .relax import DescentIntegrator, QuickMinIntegrator, Relax, RelaxResult, RelaxState, measure
from .void_expansion import VoidExpansion, VoidExpansionResult


def __getattr__(name):
    # lazy: the Brownian protocol (and its DLVO kernels) load only when asked for
    if name == "BrownianCoagulation":
        from .brownian import BrownianCoagulation

        return BrownianCoagulation
    raise AttributeError(f"module 'warpgel.protocols' has no attribute {name!r}")


__all__ = [
    "BrownianCoagulation",
    "DescentIntegrator",
    "QuickMinIntegrator",
    "Relax",
    "RelaxResult",
    "RelaxState",
    "VoidExpansion",
    "VoidExpansionResult",
    "measure",
]
