"""Step options of a Simulation (the StepOptions mixin): the fused gather + integrator step
and the spatial re-sort schedule."""

from __future__ import annotations


class StepOptions:
    """Needs _fuse, _invalidate, force_terms, _integrator, resort_every, _resort_at and
    diagnostics."""

    @property
    def fuse(self) -> bool:
        """Fuse the contact gather with the integrator step when no force term runs between
        them and the integrator offers it (DampedLeapfrog, QuickMin): one kernel less per step,
        bit-identical results (kernels/fused.py). Default: on for CUDA devices (one launch less
        per step where a thesis-scale step is launch-bound), off on the CPU, where it measured
        no gain and its second position buffer would cost 24 B per particle."""
        return self._fuse

    @fuse.setter
    def fuse(self, value: bool) -> None:
        self._fuse = bool(value)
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
