"""The engine side of the coagulation protocol: the ONE module of this package that builds
and reads the engine (the Simulation of setup.py, the DLVO force term, the bond bending term,
the Brownian integrator, device observables, force terms, diagnostics).
"""

from __future__ import annotations

import numpy as np

from . import setup as bd

time_step = bd.time_step
rebuild_skin = bd.rebuild_skin
bond_stiffness = bd.bond_stiffness


def build(structure, p, plan: dict, bond_shear_k: float, suspension_model):
    """(sim, force, integrator) for a structure: the suspension stage's potential (vdW off,
    no bonding), the bending term of rigid bonds, the Brownian integrator."""
    sim = bd.simulation(
        structure,
        dt=max(plan["dt"], plan["dt_suspension"]),
        bond_k=plan["bond_stiffness"],
        bond_shear_k=bond_shear_k,
        reach=plan["r_cut"] - p.diameter,
        skin=plan["skin"],
        capacity=p.capacity,
        contacts=p.contacts,
        device=p.device,
        seed=p.seed,
    )
    sim.dt = plan["dt_suspension"]
    force = bd.DLVOForce(sim, suspension_model, r_cut=plan["r_cut"], bonding=False)
    sim.add_force(force)
    add_bending(sim, p, plan)
    integ = bd.BrownianIntegrator(sim, temperature=p.temperature, viscosity=p.viscosity, seed=p.seed)
    sim.integrator = integ
    return sim, force, integ


def add_bending(sim, p, plan: dict, state: dict | None = None):
    """The bending term of rigid bonds (sized for the coagulation time step), or None."""
    if not p.rigid_bonds:
        return None
    k_r = bd.bending_stiffness(plan["dt"], 0.5 * p.diameter, p.viscosity, p.bond_stiffness_factor)
    term = bd.BondBending(sim, k_r)
    if state is not None:
        term.load_state(state)
    sim.add_force(term)
    return term


def reattach(sim, p, plan: dict, model, counter: np.ndarray, bending: dict | None):
    """(force, integrator) on a simulation loaded from a checkpoint: the DLVO term at
    `model`, the bending history, the integrator with its noise counter."""
    force = bd.DLVOForce(sim, model, r_cut=plan["r_cut"], bonding=p.hamaker > 0)
    sim.add_force(force)
    add_bending(sim, p, plan, bending)
    integ = bd.BrownianIntegrator(sim, temperature=p.temperature, viscosity=p.viscosity, seed=p.seed)
    integ.counter.assign(np.asarray(counter).astype(np.int32))
    sim.integrator = integ
    return force, integ


def noise_counter(integ) -> np.ndarray:
    return integ.counter.numpy()


def bending_state(sim) -> dict:
    """The rigid-bond history arrays of the simulation's bending term ({} without one)."""
    for term in sim.force_terms:
        if isinstance(term, bd.BondBending):
            return dict(term.state())
    return {}


def coordination(sim, eps: float) -> float:
    """Mean contact number: neighbours closer than (1 + eps)(r_i + r_j) (on the device)."""
    return float(np.mean(sim.coordination_numbers(eps)))


def bond_gaps(sim) -> np.ndarray:
    return sim.bond_gaps()


def engine_info(sim) -> dict:
    """The engine's run settings (provenance)."""
    return sim.info()


def bending_stiffness(dt: float, radius: float, viscosity: float, factor: float) -> float:
    return bd.bending_stiffness(dt, radius, viscosity, factor)
