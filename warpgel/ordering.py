"""Spatial ordering of particles (GPU memory locality).

A generator that places particles at random leaves their ids in spatially random order, so
neighbouring particles sit far apart in memory and every contact or cell-list kernel
gathers from scattered addresses. Renumbering the particles along a Morton (z-order) curve of
cells keeps neighbours close in memory: on an H100 the bonded random packing of 1e6
particles steps 1.74 times faster (docs/benchmarks.md). Ids are only labels, so the order
changes no physics; the generators apply it at placement, before any id is referenced.
"""

from __future__ import annotations

import numpy as np

from .box import Box

AUTO_MIN_PARTICLES = 100_000  # below this a GPU step is launch-bound and order does not matter


def morton_order(positions: np.ndarray, box: Box, cell: float) -> np.ndarray:
    """Stable permutation sorting points [m] by the Morton code of their cell of edge ~cell [m].

    Positions are wrapped into the box on periodic axes (clipped on closed ones); the cell
    grid has at most 2**21 cells per axis.
    """
    x = np.asarray(positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {x.shape}")
    if not cell > 0:
        raise ValueError(f"cell must be > 0, got {cell}")
    L = np.asarray(box.L, dtype=np.float64)
    m = np.clip((L // cell).astype(np.int64), 1, 1 << 21)
    f = np.where(np.asarray(box.periodic), np.mod(x, L), np.clip(x, 0.0, L)) / L
    c = np.minimum((f * m).astype(np.int64), m - 1)
    bits = int(np.ceil(np.log2(max(int(m.max()), 2))))
    code = np.zeros(len(x), dtype=np.int64)
    for b in range(bits):
        for ax in range(3):
            code |= ((c[:, ax] >> b) & 1) << (3 * b + ax)
    return np.argsort(code, kind="stable")


def wants_order(spatial_order: bool | None, n: int) -> bool:
    """Resolve a protocol's ``spatial_order`` option: None = automatic (n >= 1e5)."""
    return n >= AUTO_MIN_PARTICLES if spatial_order is None else bool(spatial_order)
