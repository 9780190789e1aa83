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
- --rerun FILE.rrd: the structure with its contact network and straight paths as a Rerun
  recording (`warpgel view FILE.rrd`); with several structures one recording each,
  `<rrd stem>_<input stem>.rrd` (`_t<stack>` for stacks);
- --track D: for stacked `.txyz` input, particle tracking across the stacks (maximum
  displacement D in particle diameters, --track-memory stacks may be skipped); trajectories
  (particle id, stack, x, y, z; tab-separated) go to `<o stem>_<input stem>_trajectories.txt`
  and a summary to the "tracking" entry of every stack's report.

Order (nothing is written before everything is known to work): the options and every input
and output path are checked, the inputs read, every structure analysed; then all outputs are
written together (analyze_write.py): none of them is left behind if one fails.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError
from ..io.paths import Output, check_outputs, input_file, path_arg

LIMITS = {"pore_points": 10**8, "nc_max": 1000, "l_max": 10_000, "rdf_bins": 10_000}
PORE_BINS_MAX = 10**6  # pore radius histogram bins (0.02 r0 each) a box may need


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
    p.add_argument("-o", "--output", required=True, type=path_arg, help="report.json")
    p.add_argument(
        "--table", type=path_arg, default=None, help="condensed table (CSV), one row per structure"
    )
    p.add_argument("--plots", type=path_arg, default=None, help="folder for one figure per method")
    p.add_argument("--export-paths", type=path_arg, default=None, help="folder for straight path exports")
    p.add_argument(
        "--rerun", type=path_arg, default=None, metavar="FILE.rrd", help="also write a Rerun recording"
    )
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


# -- checks ---------------------------------------------------------------------------------
def options(args):
    """The analysis Options, every value checked (each method's own rules included)."""
    from ..analysis.report import METHODS, Options, make_method, parse_methods

    methods = parse_methods(args.methods)
    if not 0 <= args.tolerance < 1:
        raise InputError(f"--tolerance must lie in [0, 1), got {args.tolerance:g}")
    if args.diameter is not None and not (np.isfinite(args.diameter) and args.diameter > 0):
        raise InputError(f"--diameter must be a positive length, got {args.diameter:g}")
    if args.box is not None and not all(np.isfinite(v) and v > 0 for v in args.box):
        raise InputError(f"--box edges must be positive lengths, got {' '.join(f'{v:g}' for v in args.box)}")
    if not 0 < args.theta_c <= 90:
        raise InputError(f"--theta-c must lie in (0, 90] degrees, got {args.theta_c:g}")
    if args.pore_points < 1:
        raise InputError(f"--pore-points must be at least 1, got {args.pore_points}")
    for key, most in LIMITS.items():
        if getattr(args, key) > most:
            raise InputError(f"--{key.replace('_', '-')} must be at most {most:g}, got {getattr(args, key)}")
    if args.track is not None and not (np.isfinite(args.track) and args.track > 0):
        raise InputError(f"--track needs a positive maximum displacement, got {args.track:g}")
    if args.track_memory < 0:
        raise InputError(f"--track-memory must be >= 0, got {args.track_memory}")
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
    for m in METHODS:  # every method's own parameter rules, before any file is read
        make_method(m, opts)
    return methods, opts


def input_paths(files) -> list[Path]:
    """Every file the inputs read (the three files of a .x/.y/.z triple), each checked."""
    from ..io import text as tio

    out = []
    for f in files:
        p = input_file(f)
        if p.suffix.lower() in tio.COMPONENT_SUFFIXES:
            out += [input_file(q) for q in tio._component_paths(p)]
        else:
            out.append(p)
    return out


def direct_outputs(args) -> list[Output]:
    return [
        Output(args.output, "-o", "json"),
        Output(args.table, "--table", "csv"),
        Output(args.plots, "--plots", "dir"),
        Output(args.export_paths, "--export-paths", "dir"),
        Output(args.rerun, "--rerun", "rrd"),
    ]


# -- reading --------------------------------------------------------------------------------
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
            try:
                s = type(s)(s.positions, s.radii, Box(L, per), s.kind, s.bonds, dict(s.attrs))
            except InputError as e:
                raise InputError(f"{path}: {e}") from None
        s.attrs.setdefault("source", str(path))
        return [s]
    if suffix not in tio.TEXT_SUFFIXES:
        raise FileFormatError(f"{path}: unknown format {suffix!r} (use .h5, {', '.join(tio.TEXT_SUFFIXES)})")
    periodic = True if args.periodic is None else args.periodic
    box = None if args.box is None else Box(args.box, periodic)
    if suffix == ".txyz":
        return tio.read_frames(path, args.diameter, box, periodic)
    return [tio.read(path, args.diameter, box, periodic)]


def load_all(args) -> tuple[list, list]:
    """([(label, structure)], [(path, frames) of the .txyz inputs]); loader notes printed."""
    items, stacked = [], []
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
    notes(caught)
    return items, stacked


def names(output: Path, labels: list[str], every: bool = False) -> list[Path]:
    """One path per label: `output` for the first (unless `every`), `<stem>_<label><suffix>`
    for the others; `_2`, `_3`, .. on clashes."""
    out, used = [], set()
    for k, lab in enumerate(labels):
        plain = k == 0 and not (every and len(labels) > 1)
        p = output if plain else output.with_name(f"{output.stem}_{lab}{output.suffix or '.json'}")
        base, i = p, 2
        while p in used:
            p = base.with_name(f"{base.stem}_{i}{base.suffix}")
            i += 1
        used.add(p)
        out.append(p)
    return out


def check_sizes(items: list, methods: list[str]) -> None:
    """Refuse boxes far larger than their particles where a method's arrays grow with the
    box: the pore-size histogram has a bin per 0.02 r0 up to the largest pore radius (at most
    half the box diagonal)."""
    if "pore_sizes" not in methods:
        return
    for lab, s in items:
        bins = 0.5 * float(np.linalg.norm(s.box.L)) / float(np.mean(s.radii)) / 0.02
        if bins > PORE_BINS_MAX:
            raise InputError(
                f"{lab}: the box ({' x '.join(f'{v:.4g}' for v in s.box.L)} m) is {bins * 0.04:.3g} particle "
                f"radii across: the pore-size histogram would need up to {bins:.3g} bins; "
                "shrink the box or leave pore_sizes out (--methods)"
            )


def notes(caught) -> None:
    seen = set()
    for w in caught:
        msg = str(w.message)
        if msg not in seen:
            seen.add(msg)
            print(f"warpgel: note: {msg}", file=sys.stderr)


# -- the verb -------------------------------------------------------------------------------
def run(args) -> int:
    import importlib.util

    from ..analysis.report import analyze
    from . import analyze_write as aw

    methods, opts = options(args)
    inputs = input_paths(args.files)
    check_outputs(direct_outputs(args), inputs)
    if args.rerun is not None and importlib.util.find_spec("rerun") is None:
        raise InputError("--rerun needs rerun-sdk: pip install 'rerun-sdk>=0.41,<0.42'")
    items, stacked = load_all(args)
    check_sizes(items, methods)
    plan = aw.Plan.make(args, items, stacked)
    check_outputs(plan.outputs(), inputs)
    tracking, trajectories = {}, []
    for path, frames in stacked if args.track is not None else ():
        summary, traj = aw.track(path, frames, args)
        dest = plan.trajectories[path]
        summary["trajectories_file"] = str(dest)
        message = f"{path.name}: {summary['n_trajectories']} trajectories over {len(frames)} stacks -> {dest}"
        trajectories.append((dest, traj, message))
        tracking.update({id(s): summary for s in frames})
    results = []
    progress = not args.no_progress and sys.stderr.isatty()
    for lab, s in items:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rep, objs = analyze(
                s, methods, opts, structure_only=not args.all_kinds, progress=progress, label=lab, keep=True
            )
        notes(caught)
        if id(s) in tracking:
            rep["tracking"] = tracking[id(s)]
        results.append((lab, s, rep, objs))
    aw.write_all(args, plan, results, trajectories, inputs)
    return 0


__all__ = ["register", "run"]
