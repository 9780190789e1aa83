"""`warpgel shear IN -o OUT.h5`: oscillatory shear in the rheometer of thesis Fig. 8.2 (G', G'').

Every option comes from the OscillatoryShear parameter schema (ShearParams;
docs/parameters.md). Parameters come from (lowest to highest precedence) the defaults
(thesis Table 8.1), `--preset thesis` (presets/shear_thesis.toml: the preparation of sec.
8.2.2 on), a TOML file (`--config`; keys are the parameter names, at the top level or in a
[shear] table) and the options given. IN: a run file or a text format the analysis reads.
Writes one HDF5 run file (docs/format.md; names in docs/mechanics.md).
"""

from __future__ import annotations

from ._mechanics import COMMON_GROUPS

GROUPS = {
    **COMMON_GROUPS,
    "oscillation (thesis sec. 8.2.5)": (
        "frequency",
        "cycles",
        "max_strain",
        "steps_per_cycle",
        "samples_per_cycle",
        "safety",
        "layers",
    ),
    "stress and moduli": ("spheres", "sphere_radius", "stress_source", "plateau_tol"),
    "checkpoints": ("checkpoint", "checkpoint_every"),
}


def register(sub):
    from ..protocols.shear import OscillatoryShear
    from ._mechanics import add_test_options

    p = sub.add_parser(
        "shear",
        help="oscillatory shear rheometer (thesis ch. 8): G', G'', plateau modulus",
        description="Shear a bonded periodic structure between particle plates with a rising "
        "oscillation amplitude; G', G'' per oscillation and the plateau modulus G'p.",
    )
    add_test_options(p, OscillatoryShear, GROUPS, run)


def run(args) -> int:
    from ..protocols.shear import OscillatoryShear
    from ._mechanics import execute_test

    res = execute_test(args, OscillatoryShear, ("shear",))
    if res is None:
        return 3
    path, r = res
    mpa = 1e-6
    print(
        f"G'p = {r['G_prime_plateau'] * mpa:.4g} MPa ({r['stress_source']}; plate "
        f"{r['G_prime_plateau_plate'] * mpa:.4g}, sample {r['G_prime_plateau_sample'] * mpa:.4g}), "
        f"last oscillation G' = {r['G_prime'] * mpa:.4g} MPa, G'' = {r['G_double_prime'] * mpa:.4g} MPa, "
        f"delta = {r['phase_angle']:.3g} rad, density scaling {r['density_scaling']:.3g}, "
        f"{r['steps']} steps, wall {r['wall_time']:.1f} s -> {path}"
    )
    return 0
