"""BondBending: bending and twisting stiffness of contact bonds (a ForceTerm with history)."""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from ...errors import InputError


class BondBending:
    """ForceTerm: bending and twisting stiffness of bonds (rigid aggregates).

    Each bond resists the relative rotation theta of its two particles with a couple
    M = -k_r theta [N m] (k_r in N m / rad; default ``bending_stiffness(sim.dt, a)``). Together
    with a tangential bond stiffness (sliding) and integrated spins, a bonded cluster then keeps
    its shape and moves as a body (it still translates and rotates freely: a rigid rotation
    has w_a = w_b and no couple). Without it bonds are hinges: bonded particles roll around
    each other. The history (theta [rad], owner) has one entry per contact slot and grows with
    the contact table (`resize`). Adds into t only.
    """

    def __init__(self, sim, k_r: float | None = None):
        from ..brownian import bending_stiffness

        a = float(np.max(sim.radii))
        k = bending_stiffness(sim.dt, a) if k_r is None else float(k_r)
        if not (k > 0 and math.isfinite(k)):
            raise InputError(f"bond bending stiffness must be finite and > 0 N m/rad, got {k}")
        self.k_r = k
        shape = (sim.n, sim.n_slots)
        self.theta = wp.zeros(shape, dtype=wp.vec3d, device=sim.device)
        self.owner = wp.full(shape, -1, dtype=wp.int32, device=sim.device)

    def launch_key(self) -> tuple:
        return (self.k_r,)

    def resize(self, slots: int) -> None:
        """Follow the contact table to `slots` per row: entries kept, new slots never used
        (owner -1, theta 0), as the kernel leaves a free slot."""
        from ..contacts import padded

        self.theta = padded(self.theta, slots, wp.vec3d(0.0, 0.0, 0.0))
        self.owner = padded(self.owner, slots, -1)

    def reorder(self, order, flipped, sim) -> None:
        """Follow a spatial re-sort (warpgel/engine/resort.py): rows move with their particle,
        owners are renamed, theta of a pair whose particles swapped storage order is negated
        (it is the rotation of the particle stored first relative to the other)."""
        new = np.empty_like(order)
        new[order] = np.arange(len(order))
        theta, owner = self.theta.numpy()[order], self.owner.numpy()[order]
        owner = np.where(owner >= 0, new[np.maximum(owner, 0)], -1).astype(np.int32)
        slot = sim.table.slot.numpy()  # already in the new order
        turn = (slot >= 0) & flipped[np.maximum(slot, 0)]
        theta[turn] = -theta[turn]
        self.theta.assign(theta)
        self.owner.assign(owner)

    def apply(self, ctx) -> None:
        from ...kernels import brownian as kb

        if ctx.contacts.slot.shape != self.theta.shape:
            raise InputError("the contact table changed size without BondBending.resize")
        wp.launch(
            kb.bond_bending,
            ctx.n,
            inputs=[ctx.particles, ctx.contacts, self.owner, self.theta, self.k_r, float(ctx.dt)],
            device=ctx.device,
            block_dim=ctx.block,
        )

    def state(self) -> dict:
        """History arrays (checkpoints)."""
        return {"theta": self.theta.numpy(), "owner": self.owner.numpy()}

    def load_state(self, state: dict) -> None:
        self.theta.assign(np.asarray(state["theta"], dtype=np.float64))
        self.owner.assign(np.asarray(state["owner"], dtype=np.int32))
