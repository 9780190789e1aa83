"""Protocols: Python loops over engine steps on one skeleton (base.py): VEM, relaxation,
Brownian coagulation, oscillatory shear, uniaxial compression."""

from .base import Checkpointer, Protocol, Result, RunState
from .relax import DescentIntegrator, QuickMinIntegrator, Relax, RelaxResult, RelaxState, measure
from .void_expansion import VoidExpansion, VoidExpansionResult


def __getattr__(name):
    # lazy: the Brownian protocol (and its DLVO kernels) load only when asked for
    if name in ("BrownianCoagulation", "CoagulationResult"):
        from . import coagulation

        return getattr(coagulation, name)
    if name in ("OscillatoryShear", "ShearParams"):
        from . import shear

        return getattr(shear, name)
    if name in ("UniaxialCompression", "CompressionParams"):
        from . import compression

        return getattr(compression, name)
    raise AttributeError(f"module 'warpgel.protocols' has no attribute {name!r}")


__all__ = [
    "BrownianCoagulation",
    "Checkpointer",
    "CoagulationResult",
    "CompressionParams",
    "DescentIntegrator",
    "OscillatoryShear",
    "Protocol",
    "QuickMinIntegrator",
    "Relax",
    "RelaxResult",
    "RelaxState",
    "Result",
    "RunState",
    "ShearParams",
    "UniaxialCompression",
    "VoidExpansion",
    "VoidExpansionResult",
    "measure",
]
