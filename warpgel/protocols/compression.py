"""`UniaxialCompression`: compression between the rheometer plates on the protocol skeleton.

One protocol cycle = one sample of the stress-strain curve (warpgel.mechanics.CompressionRun:
the upper plate moves down at h0 * strain_rate; lateral "fixed" holds the box, the
constrained modulus; "free" servoes the lateral stresses to zero, Young's modulus); a
`cycle` event after every sample (values: time, strain_zz, stress_zz, stress_xx, stress_yy,
lateral_strain_x, lateral_strain_y, broken_bonds). Set-up, checkpoints and results:
warpgel.mechanics.protocol; the physics and its sign convention (strain_zz and stress_zz
positive in compression): docs/mechanics.md.

Results (/results, SI): modulus [Pa], lateral ("fixed" or "free"), yield_strain,
yield_strength [Pa] (NaN when the curve stays linear), kink, linear_points, broken_bonds,
poisson_ratio (free), density_scaling, dt, steps. /series: strain_zz, stress_zz, stress_xx,
stress_yy, lateral_strain_x, lateral_strain_y, broken_bonds, time.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..mechanics.protocol import MechanicalTest, MechanicsState
from ..mechanics.schema import MechanicsParams
from ..params import param


@dataclass
class CompressionParams(MechanicsParams):
    """Every parameter of a uniaxial compression test (SI units); see docs/parameters.md."""

    strain_rate: float = param(
        0.01, help="compressive strain rate of the upper plate", unit="1/s", bounds="(0, inf)"
    )
    max_strain: float = param(0.01, help="final compressive strain w / h0", symbol="ε_max", bounds="(0, 0.5]")
    steps: int = param(
        40_000,
        help="engine steps of the whole test (quasi-static control: sets the density scaling)",
        bounds="[1, inf)",
    )
    samples: int = param(200, help="points of the stress-strain curve", bounds="[2, inf)")
    lateral: str = param(
        "fixed",
        help="lateral box: fixed (constrained modulus) or free (zero lateral stress: Young's modulus)",
        choices=("fixed", "free"),
    )
    servo_gain: float = param(
        1.0, help="lateral servo: fraction of the affine correction per sample", bounds="(0, 1]"
    )
    kink_tol: float = param(
        0.05, help="departure from the initial line that ends the linear part", bounds="(0, 1)"
    )
    checkpoint_every: int = param(20, help="samples between checkpoints", bounds="[1, inf)")

    def check(self) -> None:
        from ..errors import InputError

        super().check()
        if self.samples > self.steps:
            raise InputError(f"samples ({self.samples}) must not exceed steps ({self.steps})")


class UniaxialCompression(MechanicalTest):
    """Uniaxial compression of a bonded periodic structure between particle plates (module
    docstring). Parameters: CompressionParams (keywords or one object); `run(structure=)`
    tests a Structure in memory instead of the `input` file."""

    name = "compress"
    title = "uniaxial compression"
    Params = CompressionParams
    cycle_name = "sample"
    stage_name = "compression"

    def make_run(self, sim, rheometer, scale_density: bool):
        from ..mechanics import CompressionRun

        c = self.config
        return CompressionRun(
            sim,
            rheometer,
            max_strain=c.max_strain,
            strain_rate=c.strain_rate,
            steps=c.steps,
            samples=c.samples,
            lateral=c.lateral,
            safety=c.safety,
            servo_gain=c.servo_gain,
            kink_tol=c.kink_tol,
            scale_density=scale_density,
        )

    def total_steps(self) -> int:
        return self.config.steps

    def advance(self, st: MechanicsState) -> bool:
        run = st.run
        row = run.advance()
        st.sim = run.sim  # a new Simulation after every servo update (lateral "free")
        st.cycle = run.sample
        st.values = dict(row)
        return run.finished

    def describe(self, st: MechanicsState) -> str:
        return f"strain_zz = {st.values.get('strain_zz', 0.0):.4g}"

    def finish(self, st: MechanicsState):
        res = st.run.result()
        return self.make_result(st, res.series, res.results)
