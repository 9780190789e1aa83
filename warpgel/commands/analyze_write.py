"""The outputs of `warpgel analyze`, written together once every analysis is done.

`Plan` names every output file from the labels of the structures (reports, recordings,
trajectories) so that they can be checked before any analysis runs; `write_all` writes them
through one `io.atomic.Outputs`: each file goes to a temporary next to it and all are renamed
at the end, so a failing output (a full disk, a figure that cannot be drawn) leaves none of
them, not even the first report. Writers that choose their own file names inside a folder
(figures, straight path exports) write into a scratch folder first; their files are then
copied into the folder's temporaries, after a check that none of them is an input.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.atomic import Outputs
from ..io.paths import Output, refuse_inputs


@dataclass
class Plan:
    """Output paths: reports[k], recordings[k] (or None) per structure; trajectories per .txyz."""

    reports: list[Path]
    recordings: list[Path | None]
    trajectories: dict = field(default_factory=dict)

    @classmethod
    def make(cls, args, items: list, stacked: list) -> Plan:
        from .analyze import names

        labels = [lab for lab, _ in items]
        reports = names(args.output, labels)
        recs = names(args.rerun, labels, every=True) if args.rerun is not None else [None] * len(labels)
        traj = {}
        if args.track is not None:
            for path, _ in stacked:
                traj[path] = args.output.with_name(f"{args.output.stem}_{path.stem}_trajectories.txt")
        return cls(reports, recs, traj)

    def outputs(self) -> list[Output]:
        out = [Output(p, "-o", "json") for p in self.reports]
        out += [Output(p, "--rerun", "rrd") for p in self.recordings if p is not None]
        out += [Output(p, "--track", "text") for p in self.trajectories.values()]
        return out

    def files(self) -> list[Path]:
        return [*self.reports, *(p for p in self.recordings if p is not None), *self.trajectories.values()]


def track(path: Path, frames: list, args) -> tuple[dict, np.ndarray]:
    """Particle tracking over the stacks of one .txyz file: (summary, trajectories rows)."""
    from ..analysis.report import jsonable
    from ..analysis.tracking import ParticleTracker

    d0 = args.diameter if args.diameter is not None else float(2.0 * np.mean(frames[0].radii))
    tr = ParticleTracker(args.track * d0, memory=args.track_memory, box=frames[0].box)
    # Stacked rows (stack, x, y, z): stack numbers are the frame numbers (gaps are missing frames).
    rows = [
        np.column_stack([np.full(s.n, s.attrs.get("stack", k)), s.positions]) for k, s in enumerate(frames)
    ]
    tr.compute(np.concatenate(rows))
    traj = tr.trajectories
    origin = np.asarray(frames[0].attrs.get("origin", np.zeros(3)), dtype=np.float64)
    if traj.size:
        traj[:, 2:5] += origin
    return jsonable(tr.report()), traj


def _trajectories(path: Path, traj: np.ndarray) -> None:
    np.savetxt(
        path,
        traj,
        fmt=["%d", "%d", "%.17g", "%.17g", "%.17g"],
        delimiter="\t",
        header="particle_id\tstack\tx\ty\tz",
    )


def _publish(out: Outputs, scratch: Path, target: Path, inputs) -> list[Path]:
    """Stage every file written under `scratch` for the same place under `target`."""
    files = sorted(p for p in scratch.rglob("*") if p.is_file())
    finals = [target / p.relative_to(scratch) for p in files]
    refuse_inputs(finals, inputs)
    for src, dst in zip(files, finals, strict=True):
        shutil.copyfile(src, out.temp(dst))
    return finals


def _record(s, sp, path: Path, args) -> None:
    from ..structure import STRUCTURE
    from ..viz import record_structure

    drop = not args.all_kinds and bool(np.any(s.kind != STRUCTURE))
    index = np.flatnonzero(s.kind == STRUCTURE) if drop else None
    paths = sp if sp is not None and sp.enumerated else None
    record_structure(s, path, paths=paths, index=index, tolerance=args.tolerance)


def _export_paths(s, sp, directory: Path, prefix: str, lab: str, args) -> None:
    from ..structure import STRUCTURE

    if not sp.enumerated:
        print(f"warpgel: note: {lab}: too many straight paths to export", file=sys.stderr)
        return
    drop = not args.all_kinds and bool(np.any(s.kind != STRUCTURE))
    ids = np.flatnonzero(s.kind == STRUCTURE) if drop else np.arange(s.n)
    sub = s.select(ids) if drop else s
    sp.export(directory, sub, prefix=prefix, ids=ids)


def write_all(args, plan: Plan, results: list, trajectories: list, inputs) -> None:
    """Every output of the run in one transaction (module docstring); then one line each.

    results: (label, structure, report, method objects) per structure; trajectories:
    (file, rows, message) per tracked .txyz input."""
    from ..analysis.report import summary_row, write_report, write_table

    multi = len(results) > 1
    rows, done = [], [message for _, _, message in trajectories]
    with tempfile.TemporaryDirectory(prefix="warpgel-analyze-") as scratch, Outputs(plan.files()) as out:
        plots, exports = Path(scratch) / "plots", Path(scratch) / "paths"
        for dest, traj, _ in trajectories:
            _trajectories(out.temp(dest), traj)
        for (lab, s, rep, objs), dest, rec in zip(results, plan.reports, plan.recordings, strict=True):
            rep["meta"]["report"] = str(dest)
            write_report(out.temp(dest), rep)
            row = summary_row(rep)
            row["report"] = str(dest)
            rows.append(row)
            sp = objs.get("straight_paths")
            if args.plots is not None:
                from ..viz.plots import plot_report

                plot_report(rep, plots / dest.stem if multi else plots)
            if args.export_paths is not None and sp is not None:
                _export_paths(s, sp, exports, f"{dest.stem}_" if multi else "", lab, args)
            if rec is not None:
                _record(s, sp, out.temp(rec), args)
            done.append(f"{lab}: {s.n} particles -> {dest}" + (f", {rec}" if rec is not None else ""))
        if args.table is not None:
            write_table(out.temp(args.table), rows)
        if args.plots is not None and plots.exists():
            _publish(out, plots, args.plots, inputs)
        if args.export_paths is not None and exports.exists():
            _publish(out, exports, args.export_paths, inputs)
    for line in done:
        print(line, file=sys.stderr)
