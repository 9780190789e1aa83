"""The DEM engine: Simulation and its seams (no protocol logic).

    model.py        ContactModel, per-particle parameter resolution
    state.py        ParticleState: per-particle device arrays, masses from density
    contacts.py     ContactTable: pair table (each pair once) + slot rows, growth, mirror views
    mirror.py       mirror rows (checkpoint layout) -> pair table
    bonds.py        Bonds mixin: install_bonds, bond_pairs
    geometry.py     Geometry mixin: prescribed motion, set_radii, grow_radii (on the device)
    resort.py       spatial re-sort during a run, ids kept as labels
    options.py      StepOptions mixin: the fused step, the serial contact loop, the re-sort schedule
    neighbors.py    NeighborList: cell list + candidate rows, grows itself
    status.py       host side of kernels/status.py: one read per chunk -> errors, table growth
    seams.py        ForceTerm / Integrator protocols and the StepContext they receive
    integrators.py  DampedLeapfrog (default), QuickMin, Descent
    brownian.py     BrownianIntegrator, Stokes drag relations
    forces/         DLVOForce, BondBending (force terms)
    observables.py  energies, unbalanced force, contacts, coordination, stress, observe()
    graphs.py       CUDA-graph cache keyed on launch scalars
    checkpoint.py   the state arrays of a checkpoint
    simulation.py   Simulation: the orchestrator (step order in its docstring)

Importing this package compiles no kernel (kernels load at their first launch).
docs/engine.md is the reference.
"""

from .brownian import (
    BrownianIntegrator,
    bending_stiffness,
    bond_stiffness,
    diffusion_coefficient,
    drag,
    rotational_drag,
)
from .contacts import ContactTable
from .forces import BondBending, DLVOForce, device_pair_force
from .integrators import DampedLeapfrog, Descent, QuickMin
from .model import ContactModel
from .neighbors import NeighborList
from .seams import ForceTerm, Integrator, StepContext
from .simulation import Simulation
from .state import ParticleState
from .status import Diagnostics, Status

__all__ = [
    "BondBending",
    "BrownianIntegrator",
    "ContactModel",
    "ContactTable",
    "DLVOForce",
    "DampedLeapfrog",
    "Descent",
    "Diagnostics",
    "ForceTerm",
    "Integrator",
    "NeighborList",
    "ParticleState",
    "QuickMin",
    "Simulation",
    "Status",
    "StepContext",
    "bending_stiffness",
    "bond_stiffness",
    "device_pair_force",
    "diffusion_coefficient",
    "drag",
    "rotational_drag",
]
