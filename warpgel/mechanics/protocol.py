"""`MechanicalTest`: what OscillatoryShear and UniaxialCompression share on the protocol skeleton.

setup     structure (given, or read from `input`: inputs.py) -> checks -> preparation
          (optional, sec. 8.2.2) -> rheometer (plates.py) -> Simulation -> the driver
          (ShearRun / CompressionRun, which applies the density scaling)
advance   the driver's next oscillation / sample (subclasses)
checkpoint  the engine state of the driver's simulation + the driver's progress, its
          sample rows (one dataset per column), the rheometer's groups and geometry and
          the sample as tested (MechanicsState)
resume    the rheometer rebuilt from the checkpoint, the driver made on the restored
          simulation without a new density scaling, then its progress restored:
          bit-identical on the same device type
finish    the driver's analysis -> Result: /structure the sample as tested (periodic,
          bonded), /snapshots/final the rheometer at the end (plates included),
          /series, /results, /params (the parameters, `input` and the resolved ks)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..box import Box
from ..protocols.base import Protocol, Result, RunState, array_field, table_field, transient
from ..structure import Structure
from .inputs import load_structure, prepared_sample
from .plates import Rheometer, build_rheometer

GEOMETRY = ("z_lower", "z_upper", "h", "area", "sample_volume", "thickness", "n_crossing")


@dataclass
class MechanicsState(RunState):
    """A mechanical test between its plates (what a checkpoint holds besides the engine state)."""

    progress: dict | None = None  # the driver's state() without its rows
    rows: dict = table_field()  # sample rows so far: column -> array
    geometry: dict | None = None  # the rheometer's scalars (GEOMETRY)
    groups: np.ndarray = array_field()  # 0 sample, 1 lower plate, 2 upper plate
    source: np.ndarray = array_field()  # input particle each rheometer particle copies
    sample_positions: np.ndarray = array_field()  # the sample as tested [m]
    sample_radii: np.ndarray = array_field()
    sample_bonds: np.ndarray = array_field()
    sample_box: list | None = None  # its box edges [m] (periodic)
    summary: dict | None = None  # what the preparation did
    wall_setup: float = 0.0  # wall time of reading, preparing and building [s]
    run: object = transient()
    rheometer: object = transient()


def rows_to_table(rows: list[dict]) -> dict:
    """Sample rows (dicts of scalars or arrays) -> column -> float64 array (rows stacked)."""
    if not rows:
        return {}
    return {k: np.asarray([r[k] for r in rows], dtype=np.float64) for k in rows[0]}


def table_to_rows(table: dict) -> list[dict]:
    """The inverse of rows_to_table (exact: float64 throughout)."""
    if not table:
        return []
    n = len(next(iter(table.values())))
    return [{k: np.array(v[i]) if np.ndim(v) > 1 else v[i] for k, v in table.items()} for i in range(n)]


class MechanicalTest(Protocol):
    """Base of the mechanical-test protocols (module docstring). Subclasses set `stage_name`
    and implement `make_run(sim, rheometer, scale_density)`, `advance` and `finish`."""

    State = MechanicsState
    stage_name = ""

    def make_run(self, sim, rheometer, scale_density: bool):  # pragma: no cover - interface
        raise NotImplementedError

    # ------------------------------------------------------------------ parameters
    def provenance(self) -> dict:
        """/params: the parameters as given, the protocol name and ks as used."""
        return {**self.to_dict(), "protocol": self.name, "ks": self.config.shear_stiffness}

    # ------------------------------------------------------------------ skeleton steps
    def run(self, *, progress: bool = False, wall_limit_s: float | None = None, structure=None):
        """Run the test; structure: test this Structure instead of reading `input`."""
        self._structure = structure
        return super().run(progress=progress, wall_limit_s=wall_limit_s)

    def setup(self) -> MechanicsState:
        from ..engine import Simulation
        from ..errors import InputError

        c = self.config
        t0 = time.perf_counter()
        s = getattr(self, "_structure", None)
        if s is None:
            if c.input is None:
                raise InputError(f"{self.title}: give the structure to test (input)")
            s = load_structure(c.input, c.box, c.diameter)
        sample, summary = prepared_sample(s, c)
        rh = build_rheometer(sample, layers=c.layers)
        sim = Simulation(rh.structure, rh.model_for(c.contact_model()), device=c.device, seed=c.seed)
        run = self.make_run(sim, rh, scale_density=True)
        summary.update(n_sample=int(rh.sample.sum()), n_plate=int((~rh.sample).sum()))
        summary.update(n_bonds=int(len(sample.bonds)), n_crossing=int(rh.n_crossing))
        return MechanicsState(
            sim=run.sim,
            run=run,
            rheometer=rh,
            stage=self.stage_name,
            geometry={k: float(getattr(rh, k)) for k in GEOMETRY},
            groups=rh.groups.astype(np.int8),
            source=rh.source.astype(np.int64),
            sample_positions=sample.positions,
            sample_radii=sample.radii,
            sample_bonds=sample.bonds,
            sample_box=[float(v) for v in sample.box.lengths],
            summary=summary,
            wall_setup=time.perf_counter() - t0,
        )

    def before_save(self, st: MechanicsState) -> None:
        progress = st.run.state()
        st.rows = rows_to_table(progress.pop("rows"))
        st.progress = progress
        st.sim = st.run.sim

    def restore(self, sim, st: MechanicsState) -> MechanicsState:
        g = st.groups
        geo = dict(st.geometry)
        geo["n_crossing"] = int(geo["n_crossing"])
        rh = Rheometer(
            structure=sim.structure(), lower=g == 1, upper=g == 2, sample=g == 0, source=st.source, **geo
        )
        run = self.make_run(sim, rh, scale_density=False)
        run.restore({**st.progress, "rows": table_to_rows(st.rows)})
        st.sim, st.run, st.rheometer, st.stage = sim, run, rh, self.stage_name
        st.done = run.finished
        return st

    # ------------------------------------------------------------------ results
    def sample(self, st: MechanicsState) -> Structure:
        """The sample as tested (periodic, bonded)."""
        box = Box(st.sample_box, periodic=(True, True, True))
        return Structure(st.sample_positions, st.sample_radii, box, None, st.sample_bonds)

    def make_result(self, st: MechanicsState, series: dict, results: dict) -> Result:
        """The Result of a finished test (module docstring: what goes where)."""
        from ..device import describe

        sim = st.run.sim
        out = {**st.summary, **results, "steps": int(sim.step_count), "wall_time_setup": st.wall_setup}
        out["wall_time"] = self.elapsed(st)
        final = {"positions": sim.positions, "radii": sim.radii, "kind": sim.kinds, "group": st.groups}
        return Result(
            structure=self.sample(st),
            series=series,
            results=out,
            params=self.provenance(),
            snapshots={"final": final},
            device=describe(sim.device),
            seed=self.config.seed,
        )

    def progress_bar(self, st: MechanicsState):
        from ..protocols.progress import Bars

        total = self.total_steps()
        label = f"{self.name} {self.config.input or ''}".strip()

        def on(ev, bars):
            if ev.kind in ("chunk", "cycle"):
                bar = bars.open("test", total=total, desc=label, unit="step", unit_scale=True, leave=False)
                bar.update(int(ev.step) - bar.n)

        return Bars(on)

    def total_steps(self) -> int:  # pragma: no cover - interface
        raise NotImplementedError
