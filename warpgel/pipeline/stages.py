"""Pipeline stages: a registry of functions f(ctx, params, output) -> StageOutput.

Each stage declares its parameter table as a schema (warpgel/params.py), so a pipeline file
is validated, types included, before any stage runs: the protocol stages use the protocol
schemas (VEMParams, CoagulationParams, ShearParams, CompressionParams), the others their own
tables below.

The protocol stages (vem, bd, shear, compress) checkpoint to <output stem>.ckpt.h5: a stage
interrupted mid-run resumes from it on the next `warpgel run` (when its parameters are the
same) with its recorders' states, and removes it when done. The mechanical tests (shear,
compress) test the current structure and hand the sample as tested to the next stage.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from ..params import SEED_MAX, eps_param, from_mapping, param, resolve_names
from ..protocols.events import EventBus
from ..structure import STRUCTURE, Structure

STAGES: dict = {}


@dataclass(frozen=True)
class Stage:
    func: object
    params: type | None = None  # schema of the stage's [stage.params] table (None: any table)
    protocol: str | None = None  # a protocol stage: device / seed default to the pipeline's


def stage(name: str, params: type | None = None, protocol: str | None = None):
    """Register a stage function f(ctx, params, output) -> StageOutput."""

    def deco(f):
        STAGES[name] = Stage(f, params, protocol)
        return f

    return deco


@dataclass
class StageOutput:
    """What a stage leaves: its output file and the structure the next stage starts from."""

    path: Path | None
    structure: Structure | None
    summary: dict = field(default_factory=dict)


class Context:
    """Shared state of a pipeline run, handed to every stage."""

    def __init__(self, out_dir: Path, device: str, seed: int, progress: bool):
        self.out_dir = out_dir
        self.device = device
        self.seed = seed
        self.progress = progress
        self.structure: Structure | None = None
        self.structure_path: Path | None = None
        self.recorders: list = []
        self.stage_name = ""

    def emit(self, kind: str, index: int, sim=None, values: dict | None = None) -> None:
        """Send an event of the current stage to its recorders (stages without a protocol)."""
        bus = EventBus(self.stage_name)
        bus.recorders = self.recorders
        bus.emit(kind, stage=self.stage_name, index=int(index), sim=sim, values=dict(values or {}))

    def require_structure(self, what: str) -> Structure:
        if self.structure is None:
            raise InputError(
                f"stage {what!r} needs a structure: put a generating stage first or give 'input'"
            )
        return self.structure


def validate_params(name: str, params: dict, where: str, device: str, seed: int) -> None:
    """Check a stage's parameter table against its schema (InputError before anything runs)."""
    st = STAGES[name]
    if st.params is None:
        return
    if st.protocol is not None:
        table = {"device": device, "seed": seed, **resolve_names(st.params, params, where)}
        from_mapping(st.params, table, where)
    elif st.params is AnalyzeTable:
        analyze_options(params, where, device, seed)
    else:
        from_mapping(st.params, params, where)


# ---------------------------------------------------------------------- protocol stages
def _run_or_resume(cls, ctx: Context, p: dict, output: Path, **run_kw):
    """Run protocol `cls` with parameters p into `output`, or, when the stage was killed
    mid-run, continue from its checkpoint (if that checkpoint is of the same stage)."""
    ck = Path(p.setdefault("checkpoint", str(output.with_name(output.stem + ".ckpt.h5"))))
    proto = cls(**p)
    if ck.exists() and cls.checkpoint_params(ck) == proto.stored_params():
        res = cls.resume(ck, progress=ctx.progress, recorders=ctx.recorders)
    else:
        for r in ctx.recorders:
            proto.subscribe(r)
        res = proto.run(progress=ctx.progress, **run_kw)
    res.write(output)
    ck.unlink(missing_ok=True)
    return res


def _protocol_stage(cls, ctx: Context, params: dict, output: Path) -> StageOutput:
    p = {"device": ctx.device, "seed": ctx.seed, **resolve_names(cls.Params, params)}
    res = _run_or_resume(cls, ctx, p, output)
    return StageOutput(output, res.structure, _summary(res.results))


def _summary(r: dict) -> dict:
    keys = ("q_i", "z_i", "phi_T_i", "z_final", "converged", "coagulation_time", "bonds_per_particle")
    return {k: r[k] for k in keys if k in r}


def _vem_params():
    from ..protocols.void_expansion import VEMParams

    return VEMParams


def _bd_params():
    from ..protocols.coagulation import CoagulationParams

    return CoagulationParams


@stage("vem", _vem_params(), protocol="vem")
def _stage_vem(ctx: Context, params: dict, output: Path) -> StageOutput:
    from ..protocols import VoidExpansion

    return _protocol_stage(VoidExpansion, ctx, params, output)


@stage("bd", _bd_params(), protocol="bd")
def _stage_bd(ctx: Context, params: dict, output: Path) -> StageOutput:
    from ..protocols import BrownianCoagulation

    return _protocol_stage(BrownianCoagulation, ctx, params, output)


# ---------------------------------------------------------------------- mechanical tests
def _mechanics_stage(cls, ctx: Context, params: dict, output: Path) -> StageOutput:
    """A mechanical test of the current structure (the stage input or the previous stage's
    result; or the file its table names as `input`), checkpointed and resumed like the
    protocol stages; its /params `input` names the structure file. The next stage starts from
    the sample as tested (prepared, bonded)."""
    p = {"device": ctx.device, "seed": ctx.seed, **resolve_names(cls.Params, params)}
    s = None  # a stage table's own `input` file is read by the protocol
    if p.get("input") is None:
        s = ctx.require_structure(cls.name)
        p["input"] = None if ctx.structure_path is None else str(ctx.structure_path)
    res = _run_or_resume(cls, ctx, p, output, structure=s)
    keys = (
        "G_prime_plateau",
        "G_prime_plateau_plate",
        "modulus",
        "lateral",
        "yield_strain",
        "density_scaling",
    )
    return StageOutput(output, res.structure, {k: res.results[k] for k in keys if k in res.results})


def _shear_params():
    from ..protocols.shear import ShearParams

    return ShearParams


def _compress_params():
    from ..protocols.compression import CompressionParams

    return CompressionParams


@stage("shear", _shear_params(), protocol="shear")
def _stage_shear(ctx: Context, params: dict, output: Path) -> StageOutput:
    from ..protocols.shear import OscillatoryShear

    return _mechanics_stage(OscillatoryShear, ctx, params, output)


@stage("compress", _compress_params(), protocol="compress")
def _stage_compress(ctx: Context, params: dict, output: Path) -> StageOutput:
    from ..protocols.compression import UniaxialCompression

    return _mechanics_stage(UniaxialCompression, ctx, params, output)


# ---------------------------------------------------------------------- structure stages
MODEL_KEYS = ("kn", "ks", "density", "friction", "damping", "bond_normal_strength", "bond_shear_strength")
SIM_KEYS = ("safety", "capacity", "contacts", "skin")


@dataclass
class RelaxTable:
    """[stage.params] of a relax stage: contact model, engine sizes, Relax options (unset:
    the ContactModel / Simulation / Relax defaults)."""

    device: str | None = param(None, help="Warp device (default: the pipeline's)")
    seed: int | None = param(None, help="random seed (default: the pipeline's)", bounds=f"[0, {SEED_MAX}]")
    keep_voids: bool = param(False, help="relax the voids too (default: structure particles only)")
    kn: float | None = param(None, help="normal stiffness", unit="N/m", bounds="(0, inf)")
    ks: float | None = param(None, help="shear stiffness", unit="N/m", bounds="[0, inf)")
    density: float | None = param(None, help="density", unit="kg/m^3", bounds="(0, inf)")
    friction: float | None = param(None, help="friction coefficient µ", bounds="[0, inf)")
    damping: float | None = param(None, help="local damping α", bounds="[0, 1)")
    bond_normal_strength: float | None = param(None, help="bond normal strength", unit="N", bounds="(0, inf]")
    bond_shear_strength: float | None = param(None, help="bond shear strength", unit="N", bounds="(0, inf]")
    safety: float | None = param(None, help="time step / critical step", bounds="(0, 1]")
    capacity: int | None = param(None, help="neighbour table size", bounds="[1, inf)")
    contacts: int | None = param(None, help="contact slots", bounds="[1, inf)")
    skin: float | None = param(None, help="neighbour skin", unit="m", bounds="(0, inf)")
    mode: str | None = param(None, help="quickmin, descent or damped")
    force_ratio: float | None = param(None, help="balanced rule tolerance", bounds="(0, inf)")
    overlap: float | None = param(None, help="free rule: largest overlap / length", bounds="(0, inf)")
    kinetic: float | None = param(None, help="free rule: kinetic tolerance", bounds="(0, inf)")
    length: float | None = param(None, help="length unit of the tolerances", unit="m", bounds="(0, inf)")
    stiffness: float | None = param(None, help="k_ref of the kinetic rule", unit="N/m", bounds="(0, inf)")
    steps: int | None = param(None, help="fixed number of steps", bounds="[0, inf)")
    max_steps: int | None = param(None, help="step cap", bounds="[1, inf)")
    min_steps: int | None = param(None, help="no rule before this many steps", bounds="[0, inf)")
    check_every: int | None = param(None, help="steps between checks", bounds="[1, inf)")
    kinds: list | None = param(None, help="particle kinds the observations sum over")


@stage("relax", RelaxTable)
def _stage_relax(ctx: Context, params: dict, output: Path) -> StageOutput:
    """Relax the current structure (structure particles only unless keep_voids); the
    relaxation checks are the stage's cycle events."""
    from ..engine import ContactModel, Simulation
    from ..params import to_dict
    from ..protocols.relax import Relax

    t = to_dict(from_mapping(RelaxTable, params, "relax stage: "))
    given = {k: v for k, v in t.items() if v is not None}
    device, seed = given.pop("device", ctx.device), given.pop("seed", ctx.seed)
    s = ctx.require_structure("relax")
    if not given.pop("keep_voids", False):
        s = s.select(s.kind == STRUCTURE)
    model = ContactModel(**{k: given.pop(k) for k in MODEL_KEYS if k in given})
    sim_kw = {k: given.pop(k) for k in SIM_KEYS if k in given}
    relax = Relax.from_dict(given)
    sim = Simulation(s, model, device=device, seed=seed, **sim_kw)
    res = relax.run(sim, callback=lambda st: ctx.emit("cycle", st.step, sim, st.to_dict()))
    out = sim.structure()
    _write_structure(ctx, output, out, {"stage": "relax", **params}, res.to_dict())
    return StageOutput(output, out, {"reason": res.reason, "steps": res.steps})


@dataclass
class BondTable:
    """[stage.params] of a bond stage."""

    device: str | None = param(None, help="Warp device (default: the pipeline's)")
    seed: int | None = param(None, help="random seed (default: the pipeline's)", bounds=f"[0, {SEED_MAX}]")
    eps: float = eps_param("bond structure particles closer than (1 + ε)(r_i + r_j)", aliases=("tolerance",))


@stage("bond", BondTable)
def _stage_bond(ctx: Context, params: dict, output: Path) -> StageOutput:
    """Install contact bonds between structure particles closer than (1 + eps)(ri + rj)."""
    from ..engine import Simulation

    t = from_mapping(BondTable, params, "bond stage: ")
    eps, device = t.eps, t.device or ctx.device
    seed = ctx.seed if t.seed is None else t.seed
    s = ctx.require_structure("bond")
    s = s.select(s.kind == STRUCTURE)
    r = float(s.radii.max())
    sim = Simulation(s, None, device=device, seed=seed, skin=max(0.2 * r, 2.5 * eps * r), graph=False)
    nb = sim.install_bonds(eps=eps)
    out = sim.structure()
    _write_structure(ctx, output, out, {"stage": "bond", **params}, {"n_bonds": nb, "z_bonds": 2 * nb / s.n})
    return StageOutput(output, out, {"n_bonds": nb})


@dataclass
class AnalyzeTable:
    """[stage.params] of an analyze stage: `methods` plus analysis.report.Options fields."""

    methods: str = param("all", help="analysis methods: all or a comma-separated list")


def analyze_options(params: dict, where: str, device: str, seed: int):
    """(methods, Options) of an analyze stage's table (schema-checked)."""
    from ..analysis import report as rep

    p = dict(params)
    head = from_mapping(AnalyzeTable, {k: p.pop(k) for k in ("methods",) if k in p}, where)
    opts = from_mapping(rep.Options, {"device": device, "seed": seed, **p}, where)
    return head.methods, opts


@stage("analyze", AnalyzeTable)
def _stage_analyze(ctx: Context, params: dict, output: Path) -> StageOutput:
    """The analysis suite (warpgel.analysis.report) on the current structure -> JSON report."""
    from ..analysis import report as rep

    methods, opts = analyze_options(params, "analyze stage: ", ctx.device, ctx.seed)
    s = ctx.require_structure("analyze")
    report = rep.analyze(s, methods, opts, progress=False, label=str(ctx.structure_path))
    rep.write_report(output, report)
    return StageOutput(output, ctx.structure, {})


def _write_structure(ctx: Context, output: Path, s: Structure, params: dict, results: dict):
    from ..io import hdf5

    hdf5.write(output, s, params=params, results=results, device=ctx.device, seed=ctx.seed)
