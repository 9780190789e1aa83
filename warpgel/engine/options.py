"""Step options of a Simulation (the StepOptions mixin): the fused gather + integrator step,
the serial contact loop and the spatial re-sort schedule."""

from __future__ import annotations

import warp as wp

from ..errors import InputError

FUSE_MAX_N = 200_000  # the fused step's default on CUDA stops here (StepOptions.fuse)


def env_switch(name: str, default: bool) -> bool:
    """An on/off WARPGEL_* setting (kernels/env.py switch); InputError when not 0 or 1."""
    from ..kernels.env import switch

    return switch(name, default, error=InputError)


class StepOptions:
    """Needs _fuse, _serial, device, _invalidate, force_terms, _integrator, resort_every,
    _resort_at and diagnostics."""

    @property
    def fuse(self) -> bool:
        """Fuse the contact gather with the integrator step when no force term runs between
        them and the integrator offers it (DampedLeapfrog, QuickMin): one kernel less per step,
        bit-identical results (kernels/fused.py). Default: on for CUDA devices below
        FUSE_MAX_N particles (one launch less per step where a step is launch-bound: +6.9 %
        at N = 8 000, +1.8 % at 1e5, +0.2 % at 1e6 on an H100, docs/benchmarks.md), off on the
        CPU, where it measured no gain, and at larger N, where its second position buffer
        (24 B per particle) buys nothing."""
        return self._fuse

    @fuse.setter
    def fuse(self, value: bool) -> None:
        self._fuse = bool(value)
        self._invalidate()

    @property
    def serial(self) -> bool:
        """Evaluate the contact forces as one ordered loop in one thread (kernels/serial.py:
        each pair's evaluation is also its lower particle's share, no second pass) instead
        of the pair pass and the gather as two parallel kernels; bit-identical results.
        Default: on for the CPU (a single-threaded backend), off for CUDA, where it cannot
        be turned on. A fused step (`fuse`) uses the two kernels."""
        return self._serial

    @serial.setter
    def serial(self, value: bool) -> None:
        if value and wp.get_device(self.device).is_cuda:
            raise InputError("serial contact forces run on the CPU only (one thread for the whole system)")
        self._serial = bool(value)
        self._invalidate()

    def _fusable(self, chunk: int, cuda_graph: bool) -> bool:
        """The fused step applies: no force term, an integrator with fuse(), and (for graphs)
        an even chunk, so that a captured chunk ends in the buffer it started from."""
        ok = self._fuse and not self.force_terms and callable(getattr(self._integrator, "fuse", None))
        return ok and (chunk % 2 == 0 or not cuda_graph)

    def resort(self) -> None:
        """Re-sort the device arrays along a Morton curve now (host work between runs; ids and
        results unchanged: warpgel/engine/resort.py)."""
        from .resort import resort

        resort(self)
        self._resort_at = self.diagnostics.rebuilds

    def _resort_due(self) -> bool:
        """`resort_every` rebuilds have passed since the last re-sort."""
        return bool(self.resort_every) and self.diagnostics.rebuilds - self._resort_at >= self.resort_every
