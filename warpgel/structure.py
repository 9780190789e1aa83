"""A particle configuration: positions, radii, kinds, bonds in a Box (SI units)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .box import Box
from .errors import InputError

STRUCTURE, VOID, WALL = 0, 1, 2
KIND_NAMES = {STRUCTURE: "structure", VOID: "void", WALL: "wall"}


@dataclass
class Structure:
    """Particle configuration.

    positions: (N, 3) float64 [m]; radii: (N,) float64 [m] (a scalar broadcasts);
    kind: (N,) int8, 0 structure, 1 void, 2 wall; bonds: (M, 2) int32 index pairs (i < j).
    Positions are wrapped into the box along periodic axes on construction.
    """

    positions: np.ndarray
    radii: np.ndarray
    box: Box
    kind: np.ndarray | None = None
    bonds: np.ndarray | None = None
    attrs: dict = field(default_factory=dict)

    def __post_init__(self):
        x = np.asarray(self.positions, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != 3:
            raise InputError(f"positions must have shape (N, 3), got {x.shape}")
        n = x.shape[0]
        r = np.broadcast_to(np.asarray(self.radii, dtype=np.float64), (n,)).copy()
        if not np.all(np.isfinite(x)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(x), axis=1))[0])
            raise InputError(f"positions contain NaN or infinite values (particle {bad})")
        if not np.all(np.isfinite(r)) or np.any(r <= 0):
            bad = int(np.flatnonzero(~(np.isfinite(r) & (r > 0)))[0])
            raise InputError(f"radii must be finite and positive (particle {bad} has {r[bad]!r})")
        if not isinstance(self.box, Box):
            raise InputError("box must be a warpgel.Box")
        inside = self.box.inside(x)
        if not np.all(inside):
            bad = int(np.flatnonzero(~inside)[0])
            raise InputError(
                f"particle {bad} at {x[bad].tolist()} lies outside the non-periodic box "
                f"{list(self.box.lengths)}"
            )
        k = np.zeros(n, dtype=np.int8) if self.kind is None else np.asarray(self.kind, dtype=np.int8)
        if k.shape != (n,):
            raise InputError(f"kind must have shape ({n},), got {k.shape}")
        if np.any((k < 0) | (k > 2)):
            raise InputError("kind must be 0 (structure), 1 (void) or 2 (wall)")
        b = np.zeros((0, 2), dtype=np.int32) if self.bonds is None else np.asarray(self.bonds)
        b = b.reshape(-1, 2).astype(np.int32)
        if b.size and (b.min() < 0 or b.max() >= n or np.any(b[:, 0] == b[:, 1])):
            raise InputError("bonds must be pairs of distinct particle indices in [0, N)")
        b = np.sort(b, axis=1)
        self.positions = self.box.wrap(x)
        self.radii = r
        self.kind = k
        self.bonds = b

    @property
    def n(self) -> int:
        return self.positions.shape[0]

    def __len__(self) -> int:
        return self.n

    @property
    def volume_fraction(self) -> float:
        """Sum of sphere volumes over the box volume (overlaps not subtracted)."""
        return float(np.sum(4.0 / 3.0 * np.pi * self.radii**3) / self.box.volume)

    def select(self, mask) -> Structure:
        """Sub-structure of the selected particles; bonds between kept particles are kept."""
        mask = np.asarray(mask)
        idx = np.flatnonzero(mask) if mask.dtype == bool else np.asarray(mask, dtype=np.int64)
        remap = -np.ones(self.n, dtype=np.int64)
        remap[idx] = np.arange(idx.size)
        b = remap[self.bonds] if self.bonds.size else self.bonds.reshape(0, 2)
        b = b[np.all(b >= 0, axis=1)] if b.size else b
        return Structure(self.positions[idx], self.radii[idx], self.box, self.kind[idx], b, dict(self.attrs))

    def copy(self) -> Structure:
        return Structure(
            self.positions.copy(),
            self.radii.copy(),
            self.box,
            self.kind.copy(),
            self.bonds.copy(),
            dict(self.attrs),
        )
