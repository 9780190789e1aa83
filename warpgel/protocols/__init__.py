"""Protocols: Python loops over engine steps (VEM, relaxation, Brownian coagulation, ...)."""

from .relax import Relax, RelaxResult, RelaxState, measure
from .void_expansion import VoidExpansion, VoidExpansionResult

try:  # added by warpgel/protocols/brownian.py when present
    from .brownian import BrownianCoagulation  # noqa: F401
except ImportError:  # pragma: no cover - that module may not exist yet
    BrownianCoagulation = None

__all__ = ["Relax", "RelaxResult", "RelaxState", "VoidExpansion", "VoidExpansionResult", "measure"]
if BrownianCoagulation is not None:
    __all__.append("BrownianCoagulation")
