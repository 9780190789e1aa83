"""`OscillatoryShear`: the rheometer of thesis Fig. 8.2 on the protocol skeleton (sec. 8.2.5).

One protocol cycle = one oscillation (warpgel.mechanics.ShearRun: the upper plate at
u(t) = u_k sin(omega t), u_k = k / K u_max); a `chunk` event after every sample (values:
time, strain_xz, stress_xz of the chosen source, stress_xz_plate, stress_xz_sample), a
`cycle` event after every oscillation (values: oscillation, strain_amplitude,
stress_amplitude, G_star, G_prime, G_double_prime, phase_angle of the chosen source, and
G_prime_plate, G_prime_sample). Set-up, checkpoints and results: warpgel.mechanics.protocol;
the physics and its conventions: docs/mechanics.md.

Results (/results, SI: Pa, rad): G_prime, G_double_prime, phase_angle (last oscillation),
G_prime_plateau, plateau_oscillations, yield_strain, the same with _plate / _sample /
_spheres for the other stress estimators, density_scaling, dt, steps_per_cycle, frequency,
h (plate gap, the h of gamma = u / h), max_strain. /series: per oscillation G_prime,
G_double_prime, strain_amplitude, stress_amplitude, G_star, phase_angle (and suffixed);
per sample time, strain_xz, stress_xz, stress_xz_plate, stress_xz_sample,
stress_xz_spheres (samples x spheres).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..mechanics.protocol import MechanicalTest, MechanicsState
from ..mechanics.schema import MechanicsParams
from ..params import param

SOURCES = ("spheres", "sample", "plate")


@dataclass
class ShearParams(MechanicsParams):
    """Every parameter of an oscillatory shear test (SI units); see docs/parameters.md."""

    frequency: float = param(1.0, help="oscillation frequency", symbol="f", unit="Hz", bounds="(0, inf)")
    cycles: int = param(
        10, help="oscillations, amplitude rising linearly to the maximum", symbol="K", bounds="[1, inf)"
    )
    max_strain: float | None = param(
        None,
        help="largest strain amplitude u_max / h, at most 1 (none: a plate deflection u_max of 0.1 % of "
        "L_box = Lz)",
        symbol="γ_max",
        bounds="(0, inf)",
    )
    steps_per_cycle: int = param(
        40_000,
        help="engine steps per oscillation (quasi-static control: sets the density scaling)",
        symbol="N",
        bounds="[1, inf)",
    )
    samples_per_cycle: int = param(64, help="stress and strain samples per oscillation", bounds="[4, inf)")
    spheres: int = param(
        5, help="measurement spheres on the vertical centre line (0: none)", symbol="M", bounds="[0, inf)"
    )
    sphere_radius: float | None = param(
        None,
        help="measurement sphere radius (none: the largest that fits, h / (2 M))",
        unit="m",
        bounds="(0, inf)",
    )
    stress_source: str = param("spheres", help="the stress G' is taken from", choices=SOURCES)
    plateau_tol: float = param(
        0.05, help="G'p rule: an oscillation joins the plateau within this fraction", bounds="(0, 1)"
    )
    checkpoint_every: int = param(1, help="oscillations between checkpoints", bounds="[1, inf)")

    def check(self) -> None:
        super().check()
        if self.samples_per_cycle > self.steps_per_cycle:
            raise InputError(
                f"samples_per_cycle ({self.samples_per_cycle}) must not exceed steps_per_cycle "
                f"({self.steps_per_cycle})"
            )
        if self.max_strain is not None and self.max_strain > 1.0:
            raise InputError(
                f"max_strain {self.max_strain:g}: a strain amplitude above 100 % is not a small-strain "
                "oscillation (at most 1)"
            )
        if self.spheres == 0 and self.stress_source == "spheres":
            raise InputError("stress_source 'spheres' needs measurement spheres (spheres >= 1)")


class OscillatoryShear(MechanicalTest):
    """Oscillatory shear of a bonded periodic structure between particle plates (module
    docstring). Parameters: ShearParams (keywords or one object); `run(structure=)` tests a
    Structure in memory instead of the `input` file."""

    name = "shear"
    title = "oscillatory shear"
    Params = ShearParams
    cycle_name = "oscillation"
    stage_name = "oscillation"

    def make_run(self, sim, rheometer, scale_density: bool):
        from ..mechanics import MeasurementSpheres, ShearRun

        c = self.config
        spheres = None
        if c.spheres:
            spheres = MeasurementSpheres.between_plates(rheometer, count=c.spheres, radius=c.sphere_radius)
        return ShearRun(
            sim,
            rheometer,
            frequency=c.frequency,
            cycles=c.cycles,
            max_strain=c.max_strain,
            steps_per_cycle=c.steps_per_cycle,
            samples_per_cycle=c.samples_per_cycle,
            spheres=spheres,
            safety=c.safety,
            stress_source=c.stress_source,
            plateau_tol=c.plateau_tol,
            scale_density=scale_density,
        )

    def total_steps(self) -> int:
        return self.config.cycles * self.config.steps_per_cycle

    def advance(self, st: MechanicsState) -> bool:
        run = st.run

        def sample(i, row):
            self.emit("chunk", st, stage=self.stage_name, index=i, values=_scalars(row, run.source))

        rows = run.advance(sample)
        st.cycle = run.cycle
        st.values = {"oscillation": run.cycle, **_moduli(rows, run)}
        return run.finished

    def describe(self, st: MechanicsState) -> str:
        return f"G' = {st.values.get('G_prime', math.nan):.4g} Pa"

    def finish(self, st: MechanicsState):
        res = st.run.result()
        return self.make_result(st, {**res.series, **res.oscillations}, res.results)


def _scalars(row: dict, source: str) -> dict:
    """The scalar values of one sample row (the chunk event's values)."""
    out = {k: float(v) for k, v in row.items() if np.ndim(v) == 0}
    if "stress_xz_spheres" in row:
        out["stress_xz_spheres"] = float(np.mean(row["stress_xz_spheres"]))
    out["stress_xz"] = out[f"stress_xz_{source}"]
    return out


def _moduli(rows: list[dict], run) -> dict:
    """G', G'', |G*|, delta of one oscillation's rows (chosen source; plate and sample G')."""
    from ..analysis import rheology

    t = np.array([r["time"] for r in rows]) - (run.cycle - 1) / run.frequency  # (0, T]: one oscillation
    g = np.array([r["strain_xz"] for r in rows])
    out = {}
    for name in ("plate", "sample", run.source):
        key = f"stress_xz_{name}"
        s = np.array([np.mean(r[key]) for r in rows])
        m = rheology.oscillation_moduli(t, g, s, run.frequency)
        if name == run.source:
            out.update({k: float(v[-1]) for k, v in m.items()})
        else:
            out[f"G_prime_{name}"] = float(m["G_prime"][-1])
    return out
