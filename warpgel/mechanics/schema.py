"""Parameters every mechanical test shares (thesis Table 8.1, sec. 8.2.2), declared once.

`MechanicsParams` is the base of the `ShearParams` (warpgel.protocols.shear) and
`CompressionParams` (warpgel.protocols.compression) schemas: the input structure and its
optional preparation, the contact model of Table 8.1, the plates and the engine. The CLI
options, TOML keys and docs/parameters.md rows come from these declarations.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from ..params import device_param, eps_param, param, seed_param


@dataclass
class MechanicsParams:
    """Input, preparation, contact model (Table 8.1) and plates of a mechanical test (SI)."""

    input: str | None = param(
        None,
        help="structure file: a run file (.h5) or a text format the analysis reads (.xyz, .x/.y/.z, "
        ".txyz, .extxyz)",
        cli=False,
    )
    box: list | None = param(
        None,
        help="box edges [Lx, Ly, Lz] of a text input without one (none: from the file)",
        unit="m",
        cli=False,
    )
    diameter: float | None = param(
        None,
        help="particle diameter of a text input (none: from the file, else estimated)",
        unit="m",
        bounds="(0, inf)",
    )
    prepare: bool = param(
        False,
        help="prepare as in thesis sec. 8.2.2: delete voids, bond neighbours within ε, relax with "
        "velocities zeroed after every step",
    )
    eps: float = eps_param("preparation: bond pairs closer than (1 + ε)(r_i + r_j)")
    prepare_overlap: float = param(
        1e-4,
        help="preparation ends when the largest overlap is below this fraction of r_max",
        bounds="(0, 1)",
    )
    prepare_steps: int = param(20_000, help="cap on the preparation steps", bounds="[1, inf)")
    kn: float = param(100.0, help="particle normal stiffness", symbol="kn", unit="N/m", bounds="(0, inf)")
    ks: float | None = param(
        None, help="particle shear stiffness (none: kn / 10)", symbol="ks", unit="N/m", bounds="[0, inf)"
    )
    bond_normal_strength: float = param(
        1e-4, help="normal bond strength", symbol="F_n^B", unit="N", bounds="(0, inf]"
    )
    bond_shear_strength: float = param(
        1e-6, help="shear bond strength", symbol="F_s^B", unit="N", bounds="(0, inf]"
    )
    damping: float = param(0.9, help="local damping coefficient", symbol="α", bounds="[0, 1)")
    friction: float = param(0.0, help="friction coefficient", symbol="µ", bounds="[0, inf)")
    density: float = param(3690.0, help="particle density", symbol="ρ", unit="kg/m^3", bounds="(0, inf)")
    layers: int = param(3, help="particle layers per plate (one diameter each)", bounds="[1, inf)")
    safety: float = param(0.2, help="time step / critical step of the density-scaled masses", bounds="(0, 1]")
    checkpoint: str | None = param(None, help="write a resumable checkpoint to this file")
    seed: int = seed_param()
    device: str = device_param()

    def check(self) -> None:
        """Rules between fields (InputError)."""
        if self.box is not None:
            ok = len(self.box) == 3 and all(isinstance(v, int | float) and v > 0 for v in self.box)
            if not ok:
                raise InputError(f"box must be three edge lengths > 0 [m], got {self.box!r}")

    @property
    def shear_stiffness(self) -> float:
        """ks [N/m] as used: the given value, else kn / 10 (Table 8.1: kn / ks = 10)."""
        return self.kn / 10.0 if self.ks is None else float(self.ks)

    def contact_model(self):
        """The ContactModel of Table 8.1 (with the given values)."""
        from ..engine import ContactModel

        return ContactModel(
            kn=self.kn,
            ks=self.shear_stiffness,
            density=self.density,
            friction=self.friction,
            damping=self.damping,
            bond_normal_strength=self.bond_normal_strength,
            bond_shear_strength=self.bond_shear_strength,
        )
