"""`warpgel relax IN -o OUT.h5`: relax a structure until a stop rule holds (the relax stage as a verb).

The `Relax` protocol of warpgel/protocols/relax.py with its stop rules (balanced, free,
fixed steps, cap): the structure particles of IN (voids too with --keep-voids) in a
Simulation of the contact model given, relaxed in place. Options are the relax stage's
schema (`warpgel.pipeline.stages.RelaxTable`, docs/parameters.md), so a pipeline's
[stage.params] table and these flags take the same names. OUT holds the relaxed structure
(bonds kept), /series with one row per check (force_ratio, max_overlap, strain_energy, ...),
/results with the RelaxResult (steps, reason, last observation) and /params.
"""

from __future__ import annotations

from pathlib import Path

GROUPS = {
    "contact model (unset: ContactModel defaults)": (
        "kn",
        "ks",
        "density",
        "friction",
        "damping",
        "bond_normal_strength",
        "bond_shear_strength",
    ),
    "stop rules (protocols/relax.py)": (
        "mode",
        "force_ratio",
        "overlap",
        "kinetic",
        "length",
        "stiffness",
        "steps",
        "max_steps",
        "min_steps",
        "check_every",
        "kinds",
    ),
    "engine": ("safety", "capacity", "contacts", "skin", "keep_voids", "device", "seed"),
}
HELP = {"device": "cpu | cuda | auto (default: cuda when available)", "seed": "random seed (default 0)"}


def register(sub):
    from .. import params as schema
    from ..io.paths import path_arg
    from ..pipeline.stages import RelaxTable
    from ._generator import one_line_warnings

    p = sub.add_parser(
        "relax",
        help="relax a structure until balanced or overlap-free (stop rules of protocols/relax.py)",
        description="Relax the structure of a run file with the Relax protocol and write the result.",
    )
    p.add_argument("input", type=path_arg, help="structure file (.h5 run file or a text format)")
    p.add_argument("-o", "--output", type=path_arg, required=True, help="output HDF5 file")
    p.add_argument(
        "--rerun", default=None, metavar="FILE.rrd", help="also record the run for the Rerun viewer"
    )
    p.add_argument("--every", type=int, default=1, help="record every k-th check (with --rerun; default 1)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    schema.add_arguments(p, RelaxTable, GROUPS)
    for action in p._actions:  # the verb's wording of the two shared options
        if action.dest in HELP:
            action.help = HELP[action.dest]
    p.set_defaults(func=one_line_warnings(run))


def options(args) -> dict:
    """The RelaxTable fields given (schema-checked; --kinds takes '0' or '0,1')."""
    from .. import params as schema
    from ..errors import InputError
    from ..pipeline.stages import RelaxTable

    if isinstance(getattr(args, "kinds", None), str):
        try:
            args.kinds = [int(k) for k in args.kinds.split(",") if k.strip()]
        except ValueError:
            raise InputError(f"--kinds takes particle kinds such as 0 or 0,1, got {args.kinds!r}") from None
    given = schema.from_args(RelaxTable, args)
    return schema.to_dict(schema.from_mapping(RelaxTable, given, ""))


def build(structure, table: dict):
    """(Simulation, Relax) for `structure` from a RelaxTable dict (None: the defaults)."""
    from ..engine import ContactModel, Simulation
    from ..pipeline.stages import MODEL_KEYS, SIM_KEYS
    from ..protocols import Relax
    from ..structure import STRUCTURE

    given = {k: v for k, v in table.items() if v is not None}
    device, seed = given.pop("device", "auto"), given.pop("seed", 0)
    if not given.pop("keep_voids", False):
        structure = structure.select(structure.kind == STRUCTURE)
    model = ContactModel(**{k: given.pop(k) for k in MODEL_KEYS if k in given})
    sim_kw = {k: given.pop(k) for k in SIM_KEYS if k in given}
    sim = Simulation(structure, model, device=device, seed=seed, **sim_kw)
    return sim, Relax.from_dict(given)


class Progress:
    """A tqdm bar over the step cap, moved by the relaxation's chunk events."""

    def __init__(self, total: int):
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc="relax", unit="step", dynamic_ncols=True)
        self.start = None

    def __call__(self, event) -> None:
        if self.start is None:
            self.start = event.step
        if event.kind == "chunk":
            self.bar.n = min(event.step - self.start, self.bar.total)
            v = event.values
            self.bar.set_postfix(ratio=f"{v['force_ratio']:.2e}", overlap=f"{v['max_overlap']:.2e}")

    def close(self) -> None:
        self.bar.close()


def run(args) -> int:
    import numpy as np

    from .. import device as _device
    from ..errors import InputError
    from ..io import hdf5, read
    from ..io.paths import Output, check_outputs, input_file
    from ..pipeline.recorders import RECORDERS

    inputs = [input_file(args.input, "structure file")]
    outs = [Output(args.output, "-o", "hdf5")]
    if args.rerun:
        outs.append(Output(Path(args.rerun), "--rerun", "rrd"))
    check_outputs(outs, inputs)
    table = options(args)
    table["device"] = _device.resolve(table["device"] or "auto")
    table["seed"] = table["seed"] or 0
    sim, relax = build(read(args.input), table)
    if args.every < 1:
        raise InputError(f"--every must be an integer >= 1, got {args.every}")
    recs = [RECORDERS["rerun"](path=args.rerun, every=args.every)] if args.rerun else []
    for r in recs:
        relax.subscribe(r)
    rows: list[dict] = []
    relax.subscribe(lambda ev: rows.append({"step": ev.step, **ev.values}) if ev.kind == "chunk" else None)
    bar = None if args.no_progress else Progress(relax.steps if relax.steps is not None else relax.max_steps)
    if bar is not None:
        relax.subscribe(bar)
    try:
        res = relax.run(sim)
    finally:
        for r in [*recs, *([bar] if bar else [])]:
            r.close()
    series = {k: np.array([r[k] for r in rows], dtype=np.float64) for k in (rows[0] if rows else {})}
    params = {"input": str(args.input), **{k: v for k, v in table.items() if v is not None}}
    out = hdf5.write(
        args.output,
        sim.structure(),
        params={"protocol": "relax", **params, "relax": relax.to_dict()},
        series=series,
        results=res.to_dict(),
        device=sim.device,
        seed=table["seed"],
    )
    s = res.state
    print(
        f"relax ({relax.mode}): {res.reason} after {res.steps} steps, force ratio {s.force_ratio:.3g}, "
        f"max overlap {s.max_overlap:.3g} m, strain energy {s.strain_energy:.3g} J, "
        f"{s.contacts_per_particle:.2f} contacts per particle -> {out}"
    )
    return 0
