"""Full checkpoints: every array and counter a Simulation needs to resume bit-identically."""

from __future__ import annotations

import json

import h5py
import numpy as np

from ..errors import FileFormatError
from .atomic import atomic_path
from .hdf5 import _group, _json_default, _open, provenance, read_structure_group, write_structure_group


def save(path, sim, *, params: dict | None = None, extra=None):
    """Write `sim` to `path` atomically (HDF5: /structure + /checkpoint). extra(f), if given,
    adds a protocol's own groups to the open file inside the same atomic write."""
    state = sim.state_dict()
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        for k, v in provenance(sim.device, sim.seed).items():
            f.attrs[k] = v
        write_structure_group(f.create_group("structure"), sim.structure())
        g = f.create_group("checkpoint")
        for name, arr in state.items():
            if name == "scalars":
                continue
            g.create_dataset(name, data=arr)
        g.attrs["scalars"] = json.dumps(state["scalars"])
        g.attrs["model"] = json.dumps(sim.model.to_dict(), default=_json_default)
        f.create_group("params").attrs["json"] = json.dumps(params or sim.info(), default=_json_default)
        if extra is not None:
            extra(f)
    return path


def load(path, device: str = "auto", **kw):
    """Rebuild a Simulation from a checkpoint written by save()."""
    from ..engine import ContactModel, Simulation

    with _open(path) as f:
        if "checkpoint" not in f or not isinstance(f["checkpoint"], h5py.Group):
            raise FileFormatError(f"{path}: no /checkpoint group (not a checkpoint file)")
        g = f["checkpoint"]
        names = [*Simulation.STATE_ARRAYS, "rho"]
        missing = [n for n in names if n not in g] + [a for a in ("scalars", "model") if a not in g.attrs]
        if missing:
            raise FileFormatError(f"{path}: checkpoint lacks {', '.join(missing)}")
        try:
            state = {name: np.asarray(g[name]) for name in names}
            state["scalars"] = json.loads(g.attrs["scalars"])
            model = json.loads(g.attrs["model"])
        except (OSError, TypeError, ValueError):
            raise FileFormatError(f"{path}: damaged checkpoint (unreadable arrays or settings)") from None
        structure = read_structure_group(_group(f, "structure", path), str(path))
    structure.bonds = np.zeros((0, 2), dtype=np.int32)  # bonds come from the history table
    sc = state["scalars"]
    cm = ContactModel(
        kn=state["kn"],
        ks=state["ks"],
        density=state["rho"],
        friction=model["friction"],
        damping=model["damping"],
        bond_normal_strength=float(model["bond_normal_strength"]),
        bond_shear_strength=float(model["bond_shear_strength"]),
    )
    sim = Simulation(
        structure,
        cm,
        device=device,
        dt=None,
        safety=1.0,
        skin=sc["skin"],
        reach=sc["reach"],
        capacity=sc["capacity"],
        contacts=sc["contacts"],
        density_scaling=sc["density_scaling"],
        seed=sc["seed"],
        **kw,
    )
    # exact positions (the Structure wrap could move a coordinate sitting exactly on L)
    sim.load_state(state)
    return sim
