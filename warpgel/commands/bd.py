"""`warpgel generate bd`: Brownian coagulation of a DLVO suspension into a gel (thesis sec. 3.4).

Every option comes from the BrownianCoagulation parameter schema (CoagulationParams;
docs/parameters.md). Parameters come from (lowest to highest precedence) the defaults,
`--preset thesis` (the thesis recipe, presets/bd_thesis.toml), a TOML file (`--config`;
keys are the parameter names, at the top level or in a [bd] table) and the options given.
Writes one HDF5 run file (docs/format.md).
"""

from __future__ import annotations

from pathlib import Path

GROUPS = {
    "suspension and potential (thesis Table 3.2)": (
        "n_particles",
        "phi",
        "psi0",
        "kappa",
        "ionic_strength",
        "path",
        "psi_initial",
        "kappa_initial",
        "ramp_time",
        "hamaker",
        "diameter",
        "epsilon_r",
        "temperature",
        "valency",
        "viscosity",
        "min_gap",
    ),
    "stages and stopping rule": (
        "equilibration_time",
        "max_time",
        "max_steps",
        "max_wall_time",
        "check_interval",
        "unbonded_tolerance",
        "secondary_tolerance",
        "min_time",
        "eps",
    ),
    "time step, bonds and engine": (
        "resolution",
        "dt",
        "bond_stiffness_factor",
        "bond_shear_stiffness",
        "rigid_bonds",
        "skin",
        "rebuild_steps",
        "capacity",
        "contacts",
        "chunk",
        "spatial_order",
    ),
    "checkpoints": ("checkpoint", "checkpoint_every", "checkpoint_interval"),
}


def register(sub):
    from ..io.paths import path_arg
    from ..protocols.coagulation import BrownianCoagulation
    from ._generator import add_options, one_line_warnings

    p = sub.add_parser(
        "bd",
        help="Brownian coagulation (DLVO) of a stable suspension into a particle gel",
        description="Brownian dynamics with DLVO forces: stable suspension, destabilisation (dpH or dI "
        "path, step or ramp), irreversible coagulation until one percolating cluster.",
    )
    p.add_argument("-o", "--output", type=path_arg, default=None, help="output HDF5 file (e.g. bd.h5)")
    p.add_argument("--plan", action="store_true", help="print the time step and run plan, run nothing")
    add_options(p, BrownianCoagulation, GROUPS, "bd")
    p.set_defaults(func=one_line_warnings(run))


def parameters(args) -> dict:
    """Protocol parameters: preset < --config < options."""
    from ..protocols.coagulation import BrownianCoagulation
    from ._generator import layers

    return layers(args, BrownianCoagulation, "bd", ("bd", "brownian"))


def build(args):
    from ..protocols.coagulation import BrownianCoagulation

    return BrownianCoagulation(**parameters(args))


def _changes(args) -> dict:
    from ..protocols.coagulation import BrownianCoagulation
    from ._generator import given

    return {k: v for k, v in given(args, BrownianCoagulation).items() if k not in ("device", "seed")}


def _print_plan(plan: dict) -> None:
    import json

    keep = ("dt", "dt_suspension", "r_cut", "skin", "bond_stiffness", "equilibration_steps", "max_steps")
    print(plan["describe"])
    print(json.dumps({k: plan[k] for k in keep} | {"final_potential": plan["final_potential"]}, indent=1))


def run(args) -> int:
    from ..errors import InputError
    from ..protocols.coagulation import BrownianCoagulation
    from ._generator import execute

    if args.resume is None and args.output is None and not args.plan:
        raise InputError("give an output file with -o (e.g. -o bd.h5)")
    progress = not args.no_progress
    if args.resume is None:
        proto = build(args)
        plan = proto.plan()
        if args.plan:
            _print_plan(plan)
            return 0
        out = args.output
        announce = plan["describe"] if progress else None
        res = execute(args, BrownianCoagulation, lambda _: proto, _changes, output=out, announce=announce)
    else:
        out = args.output or Path(args.resume).with_name(Path(args.resume).stem + "_final.h5")
        res = execute(args, BrownianCoagulation, build, _changes, output=out)
    if res is None:
        return 3
    path = res.write(out)
    r = res.results
    state = "one percolating cluster" if r["converged"] else "time cap reached (not converged)"
    print(
        f"{state}: {r['coagulation_steps']} steps, t = {r['coagulation_time']:.4g} s, "
        f"largest cluster {r['largest_cluster_fraction']:.4f}, bonds/particle {r['bonds_per_particle']:.3f}, "
        f"z = {r['z']:.3f}, max interpenetration {100 * r['interpenetration_max_d0']:.2f}% d0, "
        f"wall {r['wall_time']:.1f} s -> {path}"
    )
    return 0
