"""`warpgel plot RESULTS... -o DIR`: the thesis figures the given result files support.

RESULTS are HDF5 run files (VEM, shear) and analysis reports (report.json); which figure
needs what is listed in `warpgel.viz.plots` and `warpgel.viz.results`. Figures that the
inputs do not support are listed with the reason.
"""

from __future__ import annotations

import sys

from ..errors import InputError


def register(sub):
    from ..cli import add_common
    from ..io.paths import path_arg

    p = sub.add_parser("plot", help="thesis figures from result files (run .h5, report .json)")
    p.add_argument(
        "files", nargs="+", type=path_arg, metavar="RESULT", help="run file (.h5) or report (.json)"
    )
    p.add_argument("-o", "--output", type=path_arg, required=True, help="folder for the figures")
    p.add_argument("--format", default="png", help="png (default), pdf or svg")
    p.add_argument(
        "--reference", default=None, help="label of the report density differences are taken against (first)"
    )
    add_common(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..io.paths import Output, check_outputs, input_file
    from ..viz.plots import plot_results
    from ..viz.style import check_format

    check_format(args.format)
    inputs = [input_file(f, "result file") for f in args.files]
    check_outputs([Output(args.output, "-o", "dir")], inputs)

    reference = 0 if args.reference is None else args.reference
    written, skipped = plot_results(args.files, args.output, fmt=args.format, reference=reference)
    for p in written:
        print(p)
    for name, why in skipped.items():
        print(f"warpgel: note: {name} not drawn: {why}", file=sys.stderr)
    if not written:
        raise InputError("none of the inputs supports a figure (see the notes above)")
    return 0
