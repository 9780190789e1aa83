"""`warpgel generate vem`: the void expansion method (thesis chapter 6) -> one HDF5 run file.

Every VoidExpansion parameter is an option; `--config vem.toml` reads the same names
(snake_case, e.g. ``kn_v = 1e2``, plus optional [relax], [relax_blowup], [relax_final]
tables); options given on the command line override the file.
"""

from __future__ import annotations

# (option, VoidExpansion keyword, type, help)
OPTIONS = [
    ("--ns", "ns", int, "number of structure particles N_S (default 8000)"),
    ("--nv", "nv", int, "number of void particles N_V (or give --n)"),
    ("--n", "n", float, "void to structure number ratio n = N_V / N_S (default 0.25)"),
    ("--phi", "phi", float, "structure volume fraction Phi_S (default 0.4; must be < 0.62)"),
    ("--r-s", "r_s", float, "structure radius r_S [m] (default 0.25e-6)"),
    ("--r-v0", "r_v0", float, "initial void radius and growth increment r_V0 [m] (default 0.005 r_S)"),
    ("--blowup-steps", "blowup_steps", int, "structure blow-up steps m (default 10)"),
    ("--kn-s", "kn_s", float, "structure normal stiffness kn,S [N/m] (default 1e3)"),
    ("--ks-s", "ks_s", float, "structure shear stiffness ks,S [N/m] (default 1e-2)"),
    ("--kn-v", "kn_v", float, "void normal stiffness kn,V [N/m] (default 1e2)"),
    ("--ks-v", "ks_v", float, "void shear stiffness ks,V [N/m] (default 1e-2)"),
    ("--rho-s", "rho_s", float, "structure density [kg/m^3] (default 3690)"),
    ("--rho-v", "rho_v", float, "void density [kg/m^3] (default rho_S / 10)"),
    ("--alpha", "damping", float, "local damping coefficient alpha (default 0.7; 'damped' relaxation)"),
    ("--mu", "friction", float, "friction coefficient mu (default 0)"),
    ("--eps", "eps", float, "contact tolerance of z, d_eps = (1 + eps) 2 r_S (default 0.01)"),
    ("--z-target", "z_target", float, "target mean coordination z* of the final structure (default 4.68)"),
    (
        "--void-mass-floor",
        "void_mass_floor",
        float,
        "void mass floor c: m_V >= c m_S kn,V / kn,S (default 1)",
    ),
    ("--safety", "safety", float, "time step / critical step (default 0.2)"),
    ("--phi-total-max", "phi_total_max", float, "stop growth at this total volume fraction (default 0.9)"),
    ("--q-max", "q_max", float, "stop growth at this q = r_V / r_S (overrides --phi-total-max)"),
    ("--stage3-dphi", "stage3_dphi", float, "grow until Phi_T - Phi_T,i reaches this (default 0.1)"),
    ("--snapshot-every", "snapshot_every", int, "keep every k-th snapshot (default 1)"),
    ("--checkpoint", "checkpoint", str, "write a resumable checkpoint to this file"),
    ("--checkpoint-every", "checkpoint_every", int, "growth cycles between checkpoints (default 10)"),
]
RELAX_OPTIONS = [
    ("--relax-mode", "mode", str, "growth relaxation: quickmin (default), descent, damped or thesis"),
    ("--relax-steps", "steps", int, "fixed steps per growth relaxation (no stop rule)"),
    ("--relax-force-ratio", "force_ratio", float, "balanced rule tolerance (default 1e-2)"),
    ("--relax-overlap", "overlap", float, "free rule: largest overlap / r_S (default 1e-4)"),
    ("--relax-max-steps", "max_steps", int, "step cap per relaxation (default 20000)"),
    ("--relax-check-every", "check_every", int, "steps between convergence checks (default 128)"),
]


def register(sub):
    from ..cli import add_common

    p = sub.add_parser(
        "vem",
        help="void expansion method (thesis ch. 6): structure + voids grown until jammed",
        description="Generate a porous structure with the void expansion method (thesis chapter 6).",
    )
    p.add_argument("--config", default=None, help="TOML file with VoidExpansion parameters")
    p.add_argument("-o", "--output", default="vem.h5", help="output HDF5 file (default vem.h5)")
    p.add_argument("--rerun", default=None, help="also write a Rerun recording (needs warpgel.viz)")
    p.add_argument(
        "--resume", default=None, help="continue the run of this checkpoint (options given: overrides)"
    )
    p.add_argument(
        "--wall-limit", type=float, default=None, help="checkpoint and stop (exit 3) after this many s"
    )
    for opt, dest, typ, hlp in OPTIONS:
        p.add_argument(opt, dest=dest, type=typ, default=None, help=hlp)
    for opt, dest, typ, hlp in RELAX_OPTIONS:
        p.add_argument(opt, dest="relax_" + dest, type=typ, default=None, help=hlp)
    add_common(p)
    p.set_defaults(func=run)


def load_config(path) -> dict:
    from ..errors import InputError
    from ..io.toml import read_toml

    cfg = read_toml(path)
    cfg = cfg.get("vem", cfg)
    import inspect

    from ..protocols.void_expansion import VoidExpansion

    known = set(inspect.signature(VoidExpansion.__init__).parameters) - {"self"}
    bad = sorted(set(cfg) - known)
    if bad:
        raise InputError(f"{path}: unknown VEM parameter(s) {', '.join(bad)}")
    return dict(cfg)


def build(args):
    """VoidExpansion from --config and the options (options win)."""
    from ..errors import InputError
    from ..protocols.void_expansion import VoidExpansion

    kw = load_config(args.config) if args.config else {}
    for _, dest, _, _ in OPTIONS:
        v = getattr(args, dest)
        if v is not None:
            kw[dest] = v
    if args.nv is not None and "n" in kw and args.n is None:
        kw.pop("n")
    if args.n is not None and "nv" in kw and args.nv is None:
        kw.pop("nv")
    relax = kw.get("relax") or {}
    if isinstance(relax, str):
        relax = {"mode": relax}  # relax = "thesis"
    if isinstance(relax, dict):  # anything else: VoidExpansion rejects it with the reason
        flags = {dest: getattr(args, "relax_" + dest) for _, dest, _, _ in RELAX_OPTIONS}
        relax = {**relax, **{k: v for k, v in flags.items() if v is not None}}
    if relax:
        kw["relax"] = relax
    device = kw.pop("device", None)
    seed = kw.pop("seed", None)
    device = args.device if args.device != "auto" or device is None else device
    seed = args.seed if args.seed != 0 or seed is None else seed
    try:
        return VoidExpansion(**kw, device=device, seed=int(seed))
    except TypeError as e:
        raise InputError(str(e)) from None


def run(args) -> int:
    from ..errors import InputError, RunPaused
    from ..protocols.void_expansion import VoidExpansion

    vem = None if args.resume else build(args)
    callback = None
    rec = None
    if args.rerun:
        from ..scheduler import RECORDERS, Event

        rec = RECORDERS["rerun"](args.rerun, every=1)

        def callback(kind, cycle, sim, record):
            rec(Event("vem", kind, cycle, sim, record))

    try:
        if vem is None:
            from pathlib import Path

            if not Path(args.resume).exists():
                raise InputError(f"checkpoint {args.resume} not found")
            changes = {d: getattr(args, d) for _, d, _, _ in OPTIONS if getattr(args, d) is not None}
            device = None if args.device == "auto" else args.device
            res = VoidExpansion.resume(
                args.resume,
                progress=not args.no_progress,
                callback=callback,
                wall_limit_s=args.wall_limit,
                device=device,
                **changes,
            )
        else:
            res = vem.run(progress=not args.no_progress, callback=callback, wall_limit_s=args.wall_limit)
    except RunPaused as e:
        print(f"paused: {e}")
        return 3
    finally:
        if rec is not None:
            rec.close()
    out = res.write(args.output)
    r = res.results
    p = res.params
    print(
        f"VEM N_S={p['ns']} N_V={p['nv']} Phi_S={p['phi']}: q_i={r.get('q_i', float('nan')):.4f} "
        f"(q_i n^1/3={r.get('q_i_n13', float('nan')):.3f}), Phi_T,i={r.get('phi_T_i', float('nan')):.3f}, "
        f"z_i={r.get('z_i', float('nan')):.2f}, z_final={r['z_final']:.2f}, "
        f"max overlap {100 * r['overlap_max_rel']:.2f}% d_S, {r['cycles']} cycles "
        f"({r['cycles_capped']} capped), {r['steps_total']} steps, {r['wall_time_s']:.1f} s -> {out}"
    )
    return 0
