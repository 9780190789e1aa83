"""Checkpoints of the protocol skeleton: one format, one cadence unit (protocol cycles).

A checkpoint is an engine checkpoint (io.checkpoint.save: /structure, /checkpoint, /params)
plus the group /run_state, written inside the same atomic write: attrs protocol (name),
params (JSON: the protocol parameters as given), state (JSON fields of the RunState),
recorders (JSON: the states of the subscribed recorders, arrays in recorder_arrays/), and one
dataset or group per array field of the RunState (docs/format.md).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import FileFormatError, InputError, plain
from .runstate import RunState

if TYPE_CHECKING:
    from .base import Protocol

GROUP = "run_state"


# ---------------------------------------------------------------------- checkpoints
@dataclass
class Saved:
    """A checkpoint read back: protocol name, parameters, run-state group reader, recorders."""

    protocol: str
    params: dict
    state: RunState
    recorders: list


class Checkpointer:
    """Resumable checkpoints of one run: `path`, written every `every` protocol cycles
    (the one cadence unit of every protocol) and when a wall limit pauses the run."""

    def __init__(self, path, every: int):
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise InputError(f"checkpoint_every must be an integer >= 1 (cycles), got {every!r}")
        self.path = Path(path)
        self.every = every

    def due(self, cycle: int) -> bool:
        return cycle % self.every == 0

    def save(self, protocol: Protocol, state: RunState) -> Path:
        """Engine checkpoint + run state + recorder states, in one atomic write."""
        from ..io import checkpoint
        from ..io.hdf5 import _json_default

        protocol.before_save(state)
        states = zip(protocol.events.recorders, protocol.events.states(), strict=True)

        def write(f):
            g = f.create_group(GROUP)
            g.attrs["protocol"] = protocol.name
            g.attrs["params"] = json.dumps(protocol.stored_params(), default=_json_default)
            arrays = g.create_group("recorder_arrays")
            recorders = [{"type": type(r).__name__, "state": _pack(st, arrays)} for r, st in states]
            g.attrs["recorders"] = json.dumps(recorders, default=_json_default)
            saved = dataclasses.replace(state, wall=protocol.elapsed(state))
            saved.save(g)

        params = {protocol.name: protocol.provenance()}
        return checkpoint.save(self.path, state.sim, params=params, extra=write)

    @staticmethod
    def read(path, cls: type[Protocol]) -> Saved:
        """The run state of a checkpoint written by protocol class `cls` (FileFormatError
        otherwise)."""
        import h5py

        path = Path(path)
        if path.is_dir():
            raise InputError(f"{path}: is a folder, not a checkpoint file")
        try:
            with h5py.File(path, "r") as f:
                g = f[GROUP]
                name = str(g.attrs["protocol"])
                if name != cls.name:
                    raise FileFormatError(f"{path}: not a {cls.title} checkpoint (it is a {name} checkpoint)")
                arrays = g["recorder_arrays"]
                recorders = [_unpack(r, arrays) for r in json.loads(g.attrs["recorders"])]
                return Saved(name, json.loads(g.attrs["params"]), cls.State.load(g), recorders)
        except (OSError, KeyError, ValueError, TypeError) as e:
            if isinstance(e, FileFormatError):
                raise
            raise FileFormatError(f"{path}: not a {cls.title} checkpoint ({plain(str(e))})") from None


def _pack(obj, g):
    """`obj` (recorder state) with every array stored as a dataset of g and replaced by
    {"__array__": name}."""
    if isinstance(obj, np.ndarray):
        name = f"a{len(g)}"
        g.create_dataset(name, data=obj)
        return {"__array__": name}
    if isinstance(obj, dict):
        return {k: _pack(v, g) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_pack(v, g) for v in obj]
    return obj


def _unpack(obj, g):
    if isinstance(obj, dict):
        if set(obj) == {"__array__"}:
            return np.asarray(g[obj["__array__"]])
        return {k: _unpack(v, g) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_unpack(v, g) for v in obj]
    return obj
