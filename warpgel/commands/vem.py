"""`warpgel generate vem`: the void expansion method (thesis chapter 6) -> one HDF5 run file.

Every option comes from the VoidExpansion parameter schema (VEMParams; docs/parameters.md);
`--config vem.toml` reads the same names (snake_case, e.g. ``kn_v = 1e2``, at the top level
or in a [vem] table, plus optional [relax], [relax_blowup], [relax_final] tables);
`--preset thesis` selects the thesis rule (presets/vem_thesis.toml). Options given on the
command line override the file, the file overrides the preset.
"""

from __future__ import annotations

GROUPS = {
    "system (thesis Table 6.1)": ("ns", "nv", "n", "phi", "r_s", "r_v0", "blowup_steps"),
    "contacts": ("kn_s", "ks_s", "kn_v", "ks_v", "rho_s", "rho_v", "damping", "friction", "eps"),
    "growth and stop rule": (
        "z_target",
        "phi_total_max",
        "q_max",
        "stage3_dphi",
        "min_cycles_after_inflection",
    ),
    "engine": (
        "void_mass_floor",
        "safety",
        "skin",
        "capacity",
        "contacts",
        "graph",
        "timestep",
        "spatial_order",
    ),
    "output and checkpoints": ("snapshot_every", "checkpoint", "checkpoint_every"),
}


def register(sub):
    from .. import params as schema
    from ..io.paths import path_arg
    from ..protocols import VoidExpansion
    from ..protocols.void_expansion.params import RelaxFlags
    from ._generator import add_options, one_line_warnings

    p = sub.add_parser(
        "vem",
        help="void expansion method (thesis ch. 6): structure + voids grown until jammed",
        description="Generate a porous structure with the void expansion method (thesis chapter 6).",
    )
    p.add_argument(
        "-o", "--output", type=path_arg, default="vem.h5", help="output HDF5 file (default vem.h5)"
    )
    add_options(p, VoidExpansion, GROUPS, "vem")
    schema.add_arguments(p.add_argument_group("growth relaxation"), RelaxFlags, prefix="relax_")
    p.set_defaults(func=one_line_warnings(run))


def _relax_tables(d: dict) -> dict:
    """A relax mode or preset name given as a string -> {"mode": name} (so that tables merge)."""
    if isinstance(d.get("relax"), str):
        d = {**d, "relax": {"mode": d["relax"]}}
    return d


def parameters(args) -> dict:
    """VoidExpansion parameters: preset < --config < options (the relax flags into `relax`)."""
    from .. import params as schema
    from ..protocols import VoidExpansion
    from ..protocols.void_expansion.params import RelaxFlags
    from ._generator import layers

    kw = layers(args, VoidExpansion, "vem", ("vem",), _relax_tables)
    flags = schema.from_args(RelaxFlags, args, prefix="relax_")
    if flags:
        relax = kw.get("relax") or {}
        if not isinstance(relax, dict):  # anything else: VoidExpansion rejects it with the reason
            relax = {}
        kw["relax"] = {**relax, **flags}
    return kw


def build(args):
    """VoidExpansion from --preset, --config and the options (options win)."""
    from ..protocols import VoidExpansion

    return VoidExpansion(**parameters(args))


def _changes(args) -> dict:
    from ..protocols import VoidExpansion
    from ._generator import given

    return {k: v for k, v in given(args, VoidExpansion).items() if k not in ("device", "seed")}


def run(args) -> int:
    from ..protocols import VoidExpansion
    from ._generator import execute

    res = execute(args, VoidExpansion, build, _changes, output=args.output)
    if res is None:
        return 3
    out = res.write(args.output)
    r = res.results
    p = res.params
    nan = float("nan")
    print(
        f"VEM N_S={p['ns']} N_V={p['nv']} Phi_S={p['phi']}: q_i={r.get('q_i', nan):.4f} "
        f"(q_i n^1/3={r.get('q_i_n13', nan):.3f}), Phi_T,i={r.get('phi_T_i', nan):.3f}, "
        f"z_i={r.get('z_i', nan):.2f}, z_final={r['z_final']:.2f}, "
        f"max overlap {100 * r['overlap_max_rel']:.2f}% d_S, {r['cycles']} cycles "
        f"({r['cycles_capped']} capped), {r['steps_total']} steps, {r['wall_time_s']:.1f} s -> {out}"
    )
    return 0
