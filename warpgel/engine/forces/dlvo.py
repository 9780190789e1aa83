"""DLVOForce: the DLVO pair force of unbonded candidates plus irreversible bonding (a ForceTerm).

kernels/brownian.py holds the device force (the same formulas as warpgel/dlvo.py): van der
Waals (thesis eq. 3.1, capped below d0 + min_gap) plus the screened electrostatic repulsion
(eq. 3.2), along the centre line of two equal spheres. A pair whose surface gap falls below
`bond_gap` has reached the primary minimum and becomes an engine contact bond (claim_slot);
bonded pairs feel the engine's bond spring only.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from ...dlvo import DLVO
from ...errors import InputError


def _params(model: DLVO, r_cut: float, bond_gap: float, bonding: bool):
    """The kernels' DLVOParams struct of one potential (SI)."""
    from ...kernels import brownian as kb

    p = kb.DLVOParams()
    d = model.diameter
    rc = d + model.min_gap
    p.hamaker = float(model.hamaker)
    p.d0 = float(d)
    p.el = float(model.el_prefactor)
    p.kappa = float(model.kappa)
    p.r_cap = float(rc)
    p.f_cap = float(model.vdw_force(rc)) if model.hamaker > 0 else 0.0
    p.r_cut = float(r_cut)
    p.bond_gap = float(bond_gap)
    p.bonding = 1 if bonding else 0
    return p


def _eval(params: wp.array, r, device: str) -> np.ndarray:
    from ...kernels import brownian as kb

    r = np.ascontiguousarray(np.asarray(r, dtype=np.float64).ravel())
    ra = wp.array(r, dtype=wp.float64, device=device)
    out = wp.zeros(len(r), dtype=wp.float64, device=device)
    wp.launch(kb.eval_dlvo_force, len(r), inputs=[ra, params, out], device=device)
    return out.numpy()


class DLVOForce:
    """ForceTerm: DLVO pair force of unbonded candidate pairs + irreversible bonding.

    model: DLVO; r_cut: centre-distance cutoff [m] (default model.cutoff(), >= 1.5 d0);
    bond_gap: surface gap below which a pair bonds [m] (default model.min_gap); bonding:
    on/off. The simulation's reach must cover the cutoff (reach >= r_cut - d0). Parameters
    live in a device array, so ``set`` changes them without invalidating captured CUDA graphs.
    Adds into f only (no torque); opens bonds through claim_slot.
    """

    def __init__(
        self,
        sim,
        model: DLVO,
        *,
        r_cut: float | None = None,
        bond_gap: float | None = None,
        bonding: bool = True,
    ):
        r = sim.radii
        d = model.diameter
        if not np.allclose(r, 0.5 * d, rtol=1e-9, atol=0):
            raise InputError(
                f"the DLVO force is for equal spheres: all radii must be diameter/2 = {0.5 * d:.6g} m "
                f"(got {r.min():.6g} .. {r.max():.6g} m)"
            )
        self.device = sim.device
        self.r_cut = float(model.cutoff() if r_cut is None else r_cut)
        if self.r_cut <= d:
            raise InputError(f"DLVO cutoff {self.r_cut:.4g} m must exceed the diameter {d:.4g} m")
        if sim.reach < self.r_cut - d - 1e-12 * d:
            raise InputError(
                f"simulation reach {sim.reach:.4g} m does not cover the DLVO cutoff (needs reach >= "
                f"r_cut - d0 = {self.r_cut - d:.4g} m)"
            )
        self.bond_gap = float(model.min_gap if bond_gap is None else bond_gap)
        if not (0 <= self.bond_gap < 0.1 * d):
            raise InputError(f"bond_gap must be in [0, 0.1 d0), got {self.bond_gap}")
        self.model = model
        self.bonding = bool(bonding)
        from ...kernels import brownian as kb

        self.params = wp.array(
            [_params(model, self.r_cut, self.bond_gap, self.bonding)], dtype=kb.DLVOParams, device=self.device
        )
        self.f_pair = None  # the pair pass's forces, one per pair-table entry (apply)

    def set(self, model: DLVO | None = None, *, bonding: bool | None = None) -> None:
        """Change the potential (same diameter) and/or the bonding switch between steps."""
        if model is not None:
            if abs(model.diameter - self.model.diameter) > 1e-12 * self.model.diameter:
                raise InputError("the particle diameter cannot change during a run")
            self.model = model
        if bonding is not None:
            self.bonding = bool(bonding)
        self.params.assign([_params(self.model, self.r_cut, self.bond_gap, self.bonding)])

    def launch_key(self) -> tuple:
        """No launch scalars: every parameter lives in the device array ``params``."""
        return ()

    def apply(self, ctx) -> None:
        """Two launches (kernels/brownian.py): the pair pass into f_pair, one vec3d per
        pair-table entry (scratch, rewritten every step), then the per-particle gather.
        f_pair follows the pair table's size; the table grows only at a per-chunk check,
        which drops the captured graphs, so a new f_pair is made in the uncaptured warm-up
        chunk that follows (warpgel/engine/graphs.py), never during a capture."""
        from ...kernels import brownian as kb

        P, N, C = ctx.particles, ctx.candidates, ctx.contacts
        wp.launch(
            kb.dlvo_gather,
            ctx.n,
            inputs=[P, N, C, self.apply_pairs(ctx), ctx.status],
            device=ctx.device,
            block_dim=ctx.block,
        )

    def apply_pairs(self, ctx) -> wp.array:
        """The pair pass alone (the first launch of `apply`); returns f_pair, for an
        integrator that gathers it in its own kernel (BrownianIntegrator.apply_with)."""
        from ...kernels import brownian as kb

        P, _, C, L, periodic = ctx.tables()
        size = C.pa.shape[0]
        if self.f_pair is None or self.f_pair.shape[0] != size:
            self.f_pair = wp.empty(size, dtype=wp.vec3d, device=ctx.device)
        args = [P, C, L, periodic, self.params, self.f_pair]
        wp.launch(kb.dlvo_pairs, size, inputs=args, device=ctx.device)
        return self.f_pair

    def forces_at(self, r) -> np.ndarray:
        """The device pair force (dlvo_force) at centre distances r [m] (tests, reports)."""
        return _eval(self.params, r, self.device)


def device_pair_force(model: DLVO, r, device: str = "cpu") -> np.ndarray:
    """dlvo_force of kernels/brownian.py evaluated on `device` at centre distances r [m]."""
    from ... import device as _device
    from ...kernels import brownian as kb

    dev = _device.resolve(device)
    params = wp.array([_params(model, model.cutoff(), model.min_gap, False)], dtype=kb.DLVOParams, device=dev)
    return _eval(params, r, dev)
