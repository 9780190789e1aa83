"""Pipelines: a sequence of protocol stages from a TOML file, with recorders and a manifest.

A pipeline file::

    [pipeline]
    name = "vem-small"      # optional
    out_dir = "runs/vem"    # relative to the TOML file (default: <name>_out next to it)
    device = "cpu"          # default for every stage (cpu | cuda | auto)
    seed = 1                # default for every stage

    [[stage]]
    type = "vem"            # a name of STAGES: vem, bd, relax, bond, analyze
    output = "vem.h5"       # relative to out_dir (default: <index>_<type>.h5 / .json)
    [stage.params]          # the stage's own parameters (for vem: VoidExpansion parameters)
    ns = 300
    [[stage.recorder]]      # optional, any number (pipeline/recorders.py)
    type = "series"
    every = 5
    path = "vem_trace.h5"

    [[stage]]
    type = "analyze"        # input: the previous stage's structure
    [stage.params]
    methods = "coordination,rdf"

What a run does (`Pipeline.run`)::

    every table validated against its schema (one-line InputError before anything runs)
    for each stage i (in file order):
        input = its `input` file, else the structure file of the stage before
        key = hash(type, parameters, output, input path, SHA-256 of the input's content)
        if the manifest has stage i done with this key: skip it (resume)
        else: stage function(ctx, params) -> output file; recorders fire on its events
        manifest <- stage i done (written atomically: the checkpoint between stages)

Because a key covers the content of the stage's input, any change upstream (a stage rerun
with new parameters writes a new file) reruns every stage downstream. Each stage writes its
result to its own file, atomically; a protocol stage interrupted mid-run resumes from its
own checkpoint (stages.py).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..params import describe, from_mapping, param, seed_param
from ..structure import Structure
from .recorders import RECORDERS, RecorderTable
from .stages import STAGES, Context, validate_params


@dataclass
class PipelineTable:
    """The [pipeline] table."""

    name: str = param("pipeline", help="pipeline name")
    out_dir: str | None = param(None, help="output folder, relative to the file (default <name>_out)")
    device: str = param("auto", help="default Warp device of every stage")
    seed: int = seed_param()


@dataclass
class StageTable:
    """One [[stage]] table."""

    type: str = param("", help="stage type")
    output: str | None = param(None, help="output file, relative to out_dir")
    input: str | None = param(None, help="start from this structure file (relative to the pipeline file)")
    params: dict = param({}, help="the stage's parameters")
    recorder: list | dict | None = param(None, help="recorders of the stage")

    def check(self) -> None:
        if self.type not in STAGES:
            raise InputError(f"unknown type {self.type!r} (known: {', '.join(sorted(STAGES))})")


@dataclass
class StageSpec:
    index: int
    type: str
    params: dict
    output: Path
    recorders: list
    input: Path | None

    def key(self, input_path: Path | None) -> str:
        """Hash of what the stage's result depends on: its table and its input's content."""
        blob = json.dumps(
            {
                "type": self.type,
                "params": self.params,
                "output": str(self.output),
                "input": str(input_path),
                "input_sha256": file_hash(input_path),
            },
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


_HASHES: dict = {}


def file_hash(path: Path | None) -> str | None:
    """SHA-256 of a file's content (cached per path, size and modification time)."""
    if path is None or not Path(path).exists():
        return None
    st = Path(path).stat()
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _HASHES:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        _HASHES[key] = h.hexdigest()
    return _HASHES[key]


class Pipeline:
    """A parsed pipeline (see the module docstring). `Pipeline.from_toml(path).run()`."""

    MANIFEST = "pipeline_state.json"

    def __init__(self, config: dict, base: Path | None = None, out_dir=None):
        if not isinstance(config, dict):
            raise InputError(f"pipeline configuration must be a table, got {describe(config)}")
        base = Path(base or ".")
        unknown = sorted(set(config) - {"pipeline", "stage"})
        if unknown:
            raise InputError(f"unknown top-level key(s) {', '.join(unknown)} (known: pipeline, stage)")
        head = from_mapping(PipelineTable, config.get("pipeline", {}), "[pipeline]: ")
        self.name = head.name
        od = out_dir if out_dir is not None else (head.out_dir or f"{self.name}_out")
        self.out_dir = (base / od) if not Path(od).is_absolute() else Path(od)
        self.device, self.seed = head.device, head.seed
        stages = config.get("stage", [])
        if not isinstance(stages, list) or not all(isinstance(s, dict) for s in stages):
            bad = (
                stages if not isinstance(stages, list) else next(s for s in stages if not isinstance(s, dict))
            )
            raise InputError(f"stage must be a list of [[stage]] tables, got {describe(bad)}")
        if not stages:
            raise InputError("a pipeline needs at least one [[stage]] table")
        self.stages = [self._spec(i, st, base) for i, st in enumerate(stages)]
        self.source: Path | None = None  # the pipeline file (from_toml)

    def _spec(self, i: int, table: dict, base: Path) -> StageSpec:
        st = from_mapping(StageTable, table, f"stage {i}: ")
        where = f"stage {i} ({st.type}): "
        validate_params(st.type, st.params, where, self.device, self.seed)
        ext = ".json" if st.type == "analyze" else ".h5"
        output = self.out_dir / (st.output or f"{i:02d}_{st.type}{ext}")
        inp = (
            None
            if st.input is None
            else (base / st.input if not Path(st.input).is_absolute() else Path(st.input))
        )
        recs = [st.recorder] if isinstance(st.recorder, dict) else list(st.recorder or [])
        for k, r in enumerate(recs):
            if not isinstance(r, dict):
                raise InputError(f"{where}recorder {k} must be a table, got {describe(r)}")
            from_mapping(RecorderTable, r, f"{where}recorder {k}: ")
        return StageSpec(i, st.type, dict(st.params), output, recs, inp)

    @classmethod
    def from_toml(cls, path, out_dir=None) -> Pipeline:
        from ..io.toml import read_toml

        path = Path(path)
        if path.is_dir():
            raise InputError(f"{path}: is a folder, not a pipeline file")
        pipe = cls(read_toml(path, "pipeline file"), base=path.parent, out_dir=out_dir)
        pipe.source = path
        return pipe

    # ------------------------------------------------------------------ manifest
    @property
    def manifest_path(self) -> Path:
        return self.out_dir / self.MANIFEST

    def _read_manifest(self) -> dict:
        p = self.manifest_path
        if not p.exists():
            return {"stages": {}}
        try:
            return json.loads(p.read_text())
        except json.JSONDecodeError:
            return {"stages": {}}

    def _write_manifest(self, m: dict) -> None:
        from ..io.atomic import atomic_path

        with atomic_path(self.manifest_path) as tmp:
            tmp.write_text(json.dumps(m, indent=1, default=str))

    # ------------------------------------------------------------------ paths
    def check_paths(self, source: Path | None = None) -> None:
        """Every file the run writes, checked before it starts (warpgel.io.paths): writable,
        of its kind, no two alike; none is the pipeline file `source` or the input of this
        stage or an earlier one (a later stage may read what an earlier one wrote)."""
        from ..io.paths import Output, check_outputs, input_file, refuse_inputs, same_file

        outs = [Output(self.out_dir, "out_dir", "dir"), Output(self.manifest_path, "manifest", "json")]
        inputs = []
        for spec in self.stages:
            where = f"stage {spec.index} ({spec.type})"
            own = [Output(spec.output, f"{where} output", "json" if spec.type == "analyze" else "hdf5")]
            if STAGES[spec.type].protocol is not None:
                ck = spec.params.get("checkpoint") or spec.output.with_name(spec.output.stem + ".ckpt.h5")
                own.append(Output(ck, f"{where} checkpoint", "hdf5"))
            for k, table in enumerate(spec.recorders):
                kind = "rrd" if table.get("type") == "rerun" else "hdf5"
                own.append(Output(self._recorder_path(spec, table), f"{where} recorder {k}", kind))
            if spec.input is not None:
                if not any(same_file(spec.input, o.path) for o in outs):  # else an earlier stage makes it
                    input_file(spec.input, "structure file", f"{where} input")
                inputs.append(spec.input)
            refuse_inputs(own, inputs)
            outs += own
        check_outputs(outs, [source] if source is not None else [])

    # ------------------------------------------------------------------ run
    def run(
        self, *, progress: bool = True, resume: bool = True, device: str | None = None, recorders=None
    ) -> dict:
        """Run every stage not already finished with the same key; returns the manifest.
        recorders(spec) -> list: more recorders for each stage that runs (e.g. `--rerun`)."""
        from tqdm import tqdm

        self.check_paths(self.source)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        ctx = Context(self.out_dir, device or self.device, self.seed, progress)
        manifest = self._read_manifest() if resume else {"stages": {}}
        manifest["name"] = self.name
        bar = tqdm(total=len(self.stages), desc=self.name, unit="stage", disable=not progress, position=0)
        for spec in self.stages:
            if spec.input is not None:
                ctx.structure = _load_structure(spec.input)
                ctx.structure_path = spec.input
            key = spec.key(ctx.structure_path)
            done = manifest["stages"].get(str(spec.index))
            if done and done.get("key") == key and Path(done["output"]).exists():
                sp = done.get("structure")
                if sp:
                    ctx.structure = _load_structure(Path(sp))
                    ctx.structure_path = Path(sp)
                done["skipped"] = True
                bar.update(1)
                continue
            bar.set_postfix(stage=spec.type)
            entry = self._run_stage(ctx, spec, recorders(spec) if recorders else [])
            manifest["stages"][str(spec.index)] = {"key": key, **entry}
            self._write_manifest(manifest)
            bar.update(1)
        bar.close()
        return manifest

    def _run_stage(self, ctx: Context, spec: StageSpec, extra=()) -> dict:
        ctx.stage_name = spec.type
        ctx.recorders = [self._recorder(spec, r) for r in spec.recorders] + list(extra)
        t0 = time.perf_counter()
        out = STAGES[spec.type].func(ctx, dict(spec.params), spec.output)
        for r in ctx.recorders:
            r.close()
        ctx.recorders = []
        if out.structure is not None:
            ctx.structure = out.structure
            if out.path is not None and out.path.suffix == ".h5":
                ctx.structure_path = out.path
        return {
            "type": spec.type,
            "output": str(out.path),
            "input_sha256": file_hash(spec.input),
            "structure": None if ctx.structure_path is None else str(ctx.structure_path),
            "wall_time_s": time.perf_counter() - t0,
            "summary": out.summary,
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
        }

    def _recorder_path(self, spec: StageSpec, table: dict) -> Path:
        r = from_mapping(RecorderTable, table)
        return self.out_dir / (r.path or f"{spec.index:02d}_{spec.type}_{r.type}.h5")

    def _recorder(self, spec: StageSpec, table: dict):
        r = from_mapping(RecorderTable, table)
        return RECORDERS[r.type](path=self._recorder_path(spec, table), every=r.every)


def _load_structure(path: Path) -> Structure:
    from ..io import hdf5

    return hdf5.read_structure(path)


def run_pipeline(path, **kw) -> dict:
    """Parse and run a TOML pipeline file."""
    out_dir = kw.pop("out_dir", None)
    return Pipeline.from_toml(path, out_dir=out_dir).run(**kw)
