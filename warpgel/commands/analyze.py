"""`warpgel analyze FILE...`: the structure analysis suite (thesis appendix A.1).

Inputs: HDF5 run files (box and radii from the file) and the text formats `.x/.y/.z`, `.xyz`,
`.txyz` (every stack is analysed), `.extxyz`. Text files carry no box: give --box (and
--periodic/--no-periodic), else the bounding box of the spheres is used (with a note).

Outputs, one report per structure:
- the first structure's report goes to -o (e.g. report.json); every further one to
  `<o stem>_<input stem>.json` next to it (`_t<stack>` appended for stacks of a `.txyz` file,
  `_2`, `_3`, .. on name clashes), so each report has the binding keys at its top level;
- --table: the condensed table, one row per structure (scalar measures as columns), with the
  report file of each row;
- --plots DIR: one PNG per method (DIR/<method>.png, or DIR/<report stem>/<method>.png with
  several structures);
- --export-paths DIR: straight path particle ids per length (indices in the input file) and
  the coordinates of all particles in any path (with several structures, prefixed by the
  report stem);
- --track D: for stacked `.txyz` input, particle tracking across the stacks (maximum
  displacement D in particle diameters, --track-memory stacks may be skipped); trajectories
  (particle id, stack, x, y, z; tab-separated) go to `<o stem>_<input stem>_trajectories.txt`
  and a summary to the "tracking" entry of every stack's report.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError


def register(sub):
    from ..cli import add_common

    p = sub.add_parser(
        "analyze",
        help="structure analysis suite: contacts, g(r), angles, straight paths, pores, Voronoi, ...",
        description="Analyze particle structures (thesis appendix A.1) and write report.json.",
        epilog="With several structures the first report goes to -o and the others to "
        "<o stem>_<input stem>.json (stacks: _t<stack>); --table lists all of them.",
    )
    p.add_argument("files", nargs="+", metavar="FILE", help=".h5, .x/.y/.z, .xyz, .txyz or .extxyz")
    p.add_argument("--methods", default="all", help="all (default) or a comma-separated list of methods")
    p.add_argument(
        "--diameter", type=float, default=None, help="particle diameter d0 (default: from the file)"
    )
    p.add_argument("--tolerance", type=float, default=0.01, help="contact tolerance (default 0.01)")
    p.add_argument("--box", type=float, nargs=3, metavar=("LX", "LY", "LZ"), default=None, help="box edges")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--periodic", dest="periodic", action="store_true", default=None, help="periodic box")
    g.add_argument("--no-periodic", dest="periodic", action="store_false", help="closed box")
    p.add_argument("--theta-c", type=float, default=30.0, help="straight path cone angle [deg] (default 30)")
    p.add_argument("--l-max", type=int, default=20, help="longest straight path counted (default 20)")
    p.add_argument("--pore-points", type=int, default=1_000_000, help="pore probe test points (default 1e6)")
    p.add_argument("--nc-max", type=int, default=33, help="density fluctuation: most cells per axis (33)")
    p.add_argument("--rdf-r-max", type=float, default=5.0, help="g(r) cutoff in diameters (default 5)")
    p.add_argument("--rdf-bins", type=int, default=50, help="g(r) bins per diameter (default 50)")
    p.add_argument("--all-kinds", action="store_true", help="analyze void and wall particles too")
    p.add_argument("-o", "--output", required=True, type=Path, help="report.json")
    p.add_argument("--table", type=Path, default=None, help="condensed table (CSV), one row per structure")
    p.add_argument("--plots", type=Path, default=None, help="folder for one figure per method")
    p.add_argument("--export-paths", type=Path, default=None, help="folder for straight path exports")
    p.add_argument(
        "--track",
        type=float,
        default=None,
        metavar="D",
        help=".txyz: track particles, max displacement D [d0]",
    )
    p.add_argument("--track-memory", type=int, default=0, help="stacks a tracked particle may be missing (0)")
    add_common(p)
    p.set_defaults(func=run)


def _load(path: Path, args) -> list:
    """Structures of one input file (several for stacked .txyz)."""
    from ..box import Box
    from ..io import read_structure
    from ..io import text as tio

    if not path.exists():
        raise FileFormatError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix in (".h5", ".hdf5"):
        s = read_structure(path)
        if args.box is not None or args.periodic is not None:
            per = s.box.periodic if args.periodic is None else args.periodic
            L = s.box.L if args.box is None else args.box
            s = type(s)(s.positions, s.radii, Box(L, per), s.kind, s.bonds, dict(s.attrs))
        s.attrs.setdefault("source", str(path))
        return [s]
    if suffix not in tio.TEXT_SUFFIXES:
        raise FileFormatError(f"{path}: unknown format {suffix!r} (use .h5, {', '.join(tio.TEXT_SUFFIXES)})")
    periodic = True if args.periodic is None else args.periodic
    box = None if args.box is None else Box(args.box, periodic)
    if suffix == ".txyz":
        return tio.read_frames(path, args.diameter, box, periodic)
    return [tio.read(path, args.diameter, box, periodic)]


def _names(output: Path, labels: list[str]) -> list[Path]:
    out, used = [], set()
    for k, lab in enumerate(labels):
        p = output if k == 0 else output.with_name(f"{output.stem}_{lab}{output.suffix or '.json'}")
        base, i = p, 2
        while p in used:
            p = base.with_name(f"{base.stem}_{i}{base.suffix}")
            i += 1
        used.add(p)
        out.append(p)
    return out


def run(args) -> int:
    from ..analysis.report import Options, analyze, parse_methods, summary_row, write_report, write_table

    methods = parse_methods(args.methods)
    if args.tolerance < 0 or args.tolerance >= 1:
        raise InputError(f"--tolerance must lie in [0, 1), got {args.tolerance}")
    if args.diameter is not None and not args.diameter > 0:
        raise InputError(f"--diameter must be positive, got {args.diameter}")
    if args.box is not None and not all(v > 0 for v in args.box):
        raise InputError(f"--box edges must be positive, got {args.box}")
    if args.pore_points < 1:
        raise InputError(f"--pore-points must be at least 1, got {args.pore_points}")
    opts = Options(
        diameter=args.diameter,
        tolerance=args.tolerance,
        theta_c=args.theta_c,
        l_max=args.l_max,
        pore_points=args.pore_points,
        nc_max=args.nc_max,
        rdf_r_max=args.rdf_r_max,
        rdf_bins_per_diameter=args.rdf_bins,
        seed=args.seed,
        device=args.device,
    )
    # Read every input first, so a bad file fails before any analysis runs.
    if args.track is not None and not args.track > 0:
        raise InputError(f"--track needs a positive maximum displacement, got {args.track}")
    items = []
    stacked = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for f in args.files:
            path = Path(f)
            frames = _load(path, args)
            for s in frames:
                several = "stack" in s.attrs and len(frames) > 1
                items.append((f"{path.stem}_t{s.attrs['stack']}" if several else path.stem, s))
            if path.suffix.lower() == ".txyz":
                stacked.append((path, frames))
    _notes(caught)
    outputs = _names(args.output, [lab for lab, _ in items])
    tracking = {}
    if args.track is not None:
        for path, frames in stacked:
            summary = _track(path, frames, args)
            for s in frames:
                tracking[id(s)] = summary
    rows = []
    progress = not args.no_progress and sys.stderr.isatty()
    for (lab, s), out in zip(items, outputs, strict=True):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rep, objs = analyze(
                s, methods, opts, structure_only=not args.all_kinds, progress=progress, label=lab, keep=True
            )
        _notes(caught)
        rep["meta"]["report"] = str(out)
        if id(s) in tracking:
            rep["tracking"] = tracking[id(s)]
        write_report(out, rep)
        row = summary_row(rep)
        row["report"] = str(out)
        rows.append(row)
        multi = len(items) > 1
        if args.plots is not None:
            from ..viz.plots import plot_report

            plot_report(rep, args.plots / out.stem if multi else args.plots)
        if args.export_paths is not None and "straight_paths" in objs:
            sp = objs["straight_paths"]
            if sp.enumerated:
                drop = not args.all_kinds and (s.kind != 0).any()
                ids = np.flatnonzero(s.kind == 0) if drop else np.arange(s.n)
                sub = s.select(ids) if drop else s
                sp.export(args.export_paths, sub, prefix=f"{out.stem}_" if multi else "", ids=ids)
            else:
                print(f"warpgel: note: {lab}: too many straight paths to export", file=sys.stderr)
        print(f"{lab}: {s.n} particles -> {out}", file=sys.stderr)
    if args.table is not None:
        write_table(args.table, rows)
    return 0


def _track(path: Path, frames: list, args) -> dict:
    """Particle tracking over the stacks of one .txyz file; writes the trajectories file."""
    from ..analysis.report import jsonable
    from ..analysis.tracking import ParticleTracker
    from ..io.atomic import atomic_path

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
    out = args.output.with_name(f"{args.output.stem}_{path.stem}_trajectories.txt")
    with atomic_path(out) as tmp:
        np.savetxt(
            tmp,
            traj,
            fmt=["%d", "%d", "%.17g", "%.17g", "%.17g"],
            delimiter="\t",
            header="particle_id\tstack\tx\ty\tz",
        )
    summary = jsonable(tr.report())
    summary["trajectories_file"] = str(out)
    print(
        f"{path.name}: {tr.n_trajectories} trajectories over {len(frames)} stacks -> {out}", file=sys.stderr
    )
    return summary


def _notes(caught) -> None:
    seen = set()
    for w in caught:
        msg = str(w.message)
        if msg not in seen:
            seen.add(msg)
            print(f"warpgel: note: {msg}", file=sys.stderr)


__all__ = ["register", "run"]
