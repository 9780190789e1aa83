"""`warpgel compress IN -o OUT.h5`: uniaxial compression between the rheometer plates.

Every option comes from the UniaxialCompression parameter schema (CompressionParams;
docs/parameters.md). Parameters come from (lowest to highest precedence) the defaults
(thesis Table 8.1 contact model), a TOML file (`--config`; keys are the parameter names, at
the top level or in a [compress] table) and the options given. IN: a run file or a text
format the analysis reads. `--lateral fixed` gives the constrained modulus, `--lateral free`
(zero lateral stress) Young's modulus. Writes one HDF5 run file (docs/format.md; names in
docs/mechanics.md).
"""

from __future__ import annotations

from ._mechanics import COMMON_GROUPS

GROUPS = {
    **COMMON_GROUPS,
    "compression": (
        "strain_rate",
        "max_strain",
        "steps",
        "samples",
        "lateral",
        "servo_gain",
        "safety",
        "layers",
    ),
    "stress-strain curve": ("kink_tol",),
    "checkpoints": ("checkpoint", "checkpoint_every"),
}


def register(sub):
    from ..protocols.compression import UniaxialCompression
    from ._mechanics import add_test_options

    p = sub.add_parser(
        "compress",
        help="uniaxial compression between particle plates: modulus, yield strain and strength",
        description="Compress a bonded periodic structure between particle plates at a constant "
        "strain rate, with the box held (constrained modulus) or the lateral stress held at zero "
        "(Young's modulus); bonds may break.",
    )
    add_test_options(p, UniaxialCompression, GROUPS, run)


def run(args) -> int:
    from ..protocols.compression import UniaxialCompression
    from ._mechanics import execute_test

    res = execute_test(args, UniaxialCompression, ("compress", "compression"))
    if res is None:
        return 3
    path, r = res
    mpa = 1e-6
    kind = "constrained modulus" if r["lateral"] == "fixed" else "Young's modulus"
    print(
        f"{kind} {r['modulus'] * mpa:.4g} MPa, yield strain {r['yield_strain']:.4g}, yield strength "
        f"{r['yield_strength'] * mpa:.4g} MPa, {r['broken_bonds']} bonds broken, density scaling "
        f"{r['density_scaling']:.3g}, {r['steps']} steps, wall {r['wall_time']:.1f} s -> {path}"
    )
    return 0
