"""Checkpoint state of a Simulation: every array and counter needed to resume bit-identically.

The names are those of the HDF5 checkpoint layout (warpgel/io/checkpoint.py writes one
dataset per entry): per-particle x, v, w, f_ext, radius, kn, ks, kind, motion, inv_mass,
inv_inertia; contact rows partner, fs, bond in the (N, slots) mirror-row layout (the
engine's pair table converts to and from it: warpgel/engine/mirror.py, so checkpoints of
every engine version load); status; rho; and a JSON dict of scalars.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from ..errors import InputError

# dataset name -> (component of the Simulation, attribute)
STATE_ARRAYS = {
    "x": ("state", "x"),
    "v": ("state", "v"),
    "w": ("state", "w"),
    "f_ext": ("state", "f_ext"),
    "radius": ("state", "radius"),
    "kn": ("state", "kn"),
    "ks": ("state", "ks"),
    "kind": ("state", "kind"),
    "motion": ("state", "motion"),
    "inv_mass": ("state", "inv_mass"),
    "inv_inertia": ("state", "inv_inertia"),
    "partner": ("table", None),  # mirror rows (ContactTable.mirror / load_mirror)
    "fs": ("table", None),
    "bond": ("table", None),
    "status": ("status", "array"),
}
BY_KIND = ("kn", "ks", "inv_mass", "inv_inertia")  # (N,) or a table by kind (state.by_kind)


def _array(sim, name: str) -> wp.array:
    part, attr = STATE_ARRAYS[name]
    return getattr(getattr(sim, part), attr)


def state_dict(sim) -> dict:
    """Host copies of every state array plus the scalars (see the module docstring), with
    every particle stored at its id (a spatially re-sorted run is unsorted first)."""
    from .resort import unsort

    unsort(sim)
    d = {name: _array(sim, name).numpy().copy() for name, (_, attr) in STATE_ARRAYS.items() if attr}
    for name in BY_KIND:
        d[name] = sim.state.per_particle(name)  # (N,) even where stored by kind
    d["f_ext"] = sim.state.external_forces()  # (N, 3) even while none is set
    d["partner"], d["fs"], d["bond"] = sim.table.mirror()
    d["rho"] = sim.state.rho.copy()
    d["scalars"] = {
        "step": sim.step_count,
        "time": sim.time,
        "dt": sim.dt,
        "seed": sim.seed,
        "skin": sim.skin,
        "reach": sim.reach,
        "capacity": sim.capacity,
        "contacts": sim.n_slots,
        "density_scaling": sim.density_scaling,
        "safety": sim.safety,
        "rebuilds": sim.diagnostics.rebuilds,
    }
    return d


def load_state(sim, d: dict) -> None:
    """Assign a state_dict to `sim` (same N and slot count); the contacts enter the pair
    table (mirror.from_mirror); the status array of older checkpoints (8 to 12 slots) is
    zero-padded."""
    for name, (_, attr) in STATE_ARRAYS.items():
        val = np.asarray(d[name])
        if name == "status":
            sim.status.load(val)
            continue
        if attr is None:
            continue
        arr = _array(sim, name)
        n = sim.n if name == "f_ext" or name in BY_KIND else arr.shape[0]  # f_ext: one zero until set
        expect = (n, *arr.shape[1:]) + ((3,) if arr.dtype == wp.vec3d else ())
        if val.shape != expect:
            raise InputError(f"checkpoint array {name} has shape {val.shape}, expected {expect}")
        if name == "f_ext":
            if np.any(val != 0) or arr.shape[0] == sim.n:
                sim.state.set_external_forces(val)
            continue
        if name in BY_KIND:  # (N,) or a table by kind: set once the kinds are loaded
            continue
        arr.assign(val)
    sim.state.kind_host = np.asarray(d["kind"]).astype(sim.state.kind_host.dtype)
    for name in BY_KIND:
        sim.state.set_per_particle(name, np.asarray(d[name], dtype=np.float64))
    fs = np.asarray(d["fs"])
    if fs.shape != (sim.n, sim.n_slots, 3):
        raise InputError(f"checkpoint array fs has shape {fs.shape}, expected {(sim.n, sim.n_slots, 3)}")
    sim.table.load_mirror(d["partner"], fs, d["bond"])
    sim.state.rho = np.asarray(d["rho"], dtype=np.float64)


def info(sim) -> dict:
    """Run settings to store as provenance (Simulation.info)."""
    from .. import device as _device

    return {
        "n": sim.n,
        "device": _device.describe(sim.device),
        "dt": sim.dt,
        "dt_critical": sim.critical_dt(),
        "safety": sim.dt / sim.critical_dt(),
        "density_scaling": sim.density_scaling,
        "skin": sim.skin,
        "reach": sim.reach,
        "capacity": sim.capacity,
        "contact_slots": sim.n_slots,
        "box": sim.box.to_dict(),
        "model": sim.model.to_dict(),
        "seed": sim.seed,
        "step": sim.step_count,
        "time": sim.time,
        "rebuilds": sim.diagnostics.rebuilds,
    }
