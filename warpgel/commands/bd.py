"""`warpgel generate bd`: Brownian coagulation of a DLVO suspension into a gel (thesis sec. 3.4).

Parameters come from (lowest to highest precedence) the BrownianCoagulation defaults, a TOML
file (--config; keys are BrownianCoagulation fields, at the top level or in a [bd] table) and
the command-line flags that are given. Writes one HDF5 run file (DESIGN.md layout).
"""

from __future__ import annotations

from pathlib import Path

# flag -> BrownianCoagulation field
FLAGS = {
    "psi0": "psi0",
    "phi": "phi",
    "n": "n",
    "kappa": "kappa",
    "ionic_strength": "ionic_strength",
    "path": "path",
    "psi_initial": "psi_initial",
    "kappa_initial": "kappa_initial",
    "ramp_time": "ramp_time",
    "temperature": "temperature",
    "max_time": "max_time",
    "max_steps": "max_steps",
    "check_interval": "check_interval",
    "equilibration_time": "equilibration_time",
    "unbonded_tolerance": "unbonded_tolerance",
    "secondary_tolerance": "secondary_tolerance",
    "min_time": "min_time",
    "rigid_bonds": "rigid_bonds",
    "dt": "dt",
    "checkpoint": "checkpoint",
    "checkpoint_interval": "checkpoint_interval",
}


def register(sub):
    from ..cli import add_common

    p = sub.add_parser(
        "bd",
        help="Brownian coagulation (DLVO) of a stable suspension into a particle gel",
        description="Brownian dynamics with DLVO forces: stable suspension, destabilisation (dpH or dI "
        "path, step or ramp), irreversible coagulation until one percolating cluster.",
    )
    a = p.add_argument
    a("--psi0", type=float, default=None, help="final surface potential [V] (default 15e-3)")
    a("--phi", type=float, default=None, help="volume fraction in (0, 0.55] (default 0.4)")
    a("--n", type=int, default=None, help="number of particles (default 8000)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--kappa", type=float, default=None, help="final inverse Debye length [1/m] (default 1e8)")
    g.add_argument(
        "--ionic-strength",
        type=float,
        default=None,
        help="final ionic strength [mol/l]: sets kappa (eq. 3.3)",
    )
    a("--path", choices=("dpH", "dI"), default=None, help="destabilisation path (default dpH)")
    a("--psi-initial", type=float, default=None, help="dpH: surface potential of the suspension [V] (30e-3)")
    a("--kappa-initial", type=float, default=None, help="dI: kappa of the suspension [1/m] (kappa/3)")
    a("--ramp-time", type=float, default=None, help="linear ramp to the final potential [s] (0 = step)")
    a("--temperature", type=float, default=None, help="temperature [K] (default 293)")
    a("--max-time", type=float, default=None, help="cap on the coagulation time [s] (default 2)")
    a("--max-steps", type=int, default=None, help="cap on the coagulation steps")
    a("--check-interval", type=float, default=None, help="cluster check / series interval [s] (2e-3)")
    a("--equilibration-time", type=float, default=None, help="suspension equilibration [s] (2e-3)")
    a("--unbonded-tolerance", type=float, default=None, help="fraction allowed outside the cluster (1e-3)")
    a(
        "--secondary-tolerance",
        type=float,
        default=None,
        help="also require at most this fraction of contacts in the secondary minimum (thesis recipe: 0.185)",
    )
    a("--min-time", type=float, default=None, help="coagulate at least this long [s] (default 0)")
    a(
        "--rigid-bonds",
        action="store_const",
        const=True,
        default=None,
        help="bonds resist sliding, rolling and twisting (rigid clusters; default: central hinges)",
    )
    a("--dt", type=float, default=None, help="time step [s] (default: largest that resolves kappa)")
    a("--checkpoint", type=str, default=None, help="write a resumable checkpoint to this file")
    a("--checkpoint-interval", type=float, default=None, help="checkpoint every this coagulation time [s]")
    a("--resume", type=Path, default=None, help="continue from a checkpoint (other inputs: overrides)")
    a("--config", type=Path, default=None, help="TOML file of BrownianCoagulation parameters")
    a("--plan", action="store_true", help="print the time step and run plan, run nothing")
    a("-o", "--output", type=Path, default=None, help="output HDF5 file (e.g. bd.h5)")
    add_common(p)
    p.set_defaults(func=run)


def load_config(path: Path) -> dict:
    """Flat dict of BrownianCoagulation fields from a TOML file ([bd] table or top level)."""
    from ..io.toml import read_toml

    cfg = read_toml(path)
    for key in ("bd", "brownian"):
        if isinstance(cfg.get(key), dict):
            return dict(cfg[key])
    return cfg


def parameters(args) -> dict:
    """Protocol parameters: config file, then the flags that were given, then --device/--seed."""
    cfg = load_config(args.config) if args.config is not None else {}
    for flag, name in FLAGS.items():
        v = getattr(args, flag, None)
        if v is not None:
            cfg[name] = v
    if args.ionic_strength is not None:
        cfg.pop("kappa", None)
    elif args.kappa is not None:
        cfg.pop("ionic_strength", None)
    cfg["device"] = args.device
    cfg["seed"] = args.seed
    return cfg


def run(args) -> int:
    import json

    from ..errors import InputError
    from ..protocols.brownian import BrownianCoagulation

    if args.resume is None and args.output is None and not args.plan:
        raise InputError("give an output file with -o (e.g. -o bd.h5)")
    progress = not args.no_progress
    if args.resume is not None:
        if not args.resume.exists():
            raise InputError(f"checkpoint {args.resume} not found")
        changes = {
            name: getattr(args, flag) for flag, name in FLAGS.items() if getattr(args, flag, None) is not None
        }
        changes.pop("checkpoint", None)
        res = BrownianCoagulation.resume(args.resume, progress=progress, device=args.device, **changes)
        out = args.output or args.resume.with_name(args.resume.stem + "_final.h5")
    else:
        proto = BrownianCoagulation.from_dict(parameters(args))
        plan = proto.plan()
        if args.plan:
            keep = (
                "dt",
                "dt_suspension",
                "r_cut",
                "skin",
                "bond_stiffness",
                "equilibration_steps",
                "max_steps",
            )
            print(plan["describe"])
            print(
                json.dumps(
                    {k: plan[k] for k in keep} | {"final_potential": plan["final_potential"]}, indent=1
                )
            )
            return 0
        if progress:
            print(plan["describe"])
        res = proto.run(progress=progress)
        out = args.output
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
