"""Simulation box: edge lengths [m] and per-axis periodicity."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError


@dataclass(frozen=True)
class Box:
    """Orthorhombic box with corner at the origin, spanning [0, L) on each axis.

    lengths: edge lengths (Lx, Ly, Lz) [m]; a scalar gives a cube.
    periodic: per-axis periodicity; a bool applies to all axes.
    """

    lengths: tuple[float, float, float]
    periodic: tuple[bool, bool, bool] = (True, True, True)

    def __init__(self, lengths, periodic=True):
        lengths = np.broadcast_to(np.asarray(lengths, dtype=np.float64), (3,))
        if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
            raise InputError(f"box lengths must be finite and positive, got {lengths.tolist()}")
        periodic = np.broadcast_to(np.asarray(periodic, dtype=bool), (3,))
        object.__setattr__(self, "lengths", tuple(float(x) for x in lengths))
        object.__setattr__(self, "periodic", tuple(bool(p) for p in periodic))

    @classmethod
    def cube(cls, length: float, periodic=True) -> Box:
        return cls((length, length, length), periodic)

    @property
    def L(self) -> np.ndarray:
        """Edge lengths as a float64 array [m]."""
        return np.array(self.lengths, dtype=np.float64)

    @property
    def volume(self) -> float:
        """Box volume [m^3]."""
        return float(np.prod(self.L))

    def wrap(self, positions: np.ndarray) -> np.ndarray:
        """Positions wrapped into [0, L) along periodic axes (others untouched)."""
        x = np.array(positions, dtype=np.float64, copy=True)
        L = self.L
        for a in range(3):
            if self.periodic[a]:
                x[..., a] = np.mod(x[..., a], L[a])
                x[..., a][x[..., a] >= L[a]] = 0.0  # mod can round up to L
        return x

    def minimum_image(self, d: np.ndarray) -> np.ndarray:
        """Minimum-image version of separation vectors d [m]."""
        d = np.array(d, dtype=np.float64, copy=True)
        L = self.L
        for a in range(3):
            if self.periodic[a]:
                d[..., a] -= L[a] * np.round(d[..., a] / L[a])
        return d

    def inside(self, positions: np.ndarray) -> np.ndarray:
        """True for positions inside [0, L] along every non-periodic axis."""
        x = np.asarray(positions, dtype=np.float64)
        ok = np.ones(x.shape[0], dtype=bool)
        for a in range(3):
            if not self.periodic[a]:
                ok &= (x[:, a] >= 0.0) & (x[:, a] <= self.lengths[a])
        return ok

    def to_dict(self) -> dict:
        return {"lengths": list(self.lengths), "periodic": list(self.periodic)}
