"""The analysis suite as one call: report.json (binding keys) and the condensed table.

`analyze(structure, methods, options)` runs the selected methods on the structure particles
(kind 0; voids and walls are dropped first, as in thesis sec. 7.2.1, unless
`structure_only=False`), sharing one contact search among the contact-based methods, and
returns the report: one entry per method under its binding key plus "meta" (inputs, units,
timings). `summary_row(report)` condenses it to the scalar measures, one row per structure,
the thesis' batch output; `write_table` writes such rows as CSV.

Report keys and contents (lengths in particle diameters d0, pore radii in r0 = d0/2 as in
Fig. 5.3, angles in degrees):

    coordination         {mean, std, histogram}
    rdf                  {r, g}
    bond_angles          {theta, p}
    common_neighbors     {CN}
    dihedral_angles      {xi, p}
    straight_paths       {theta_c, l_max, counts {"3": ..}, lambda, r2, mean_length,
                          at_least {"4": .., "5": ..}}
    pore_sizes           {r, E_V, P_greater, a, b, r2, I_ps}
    density_fluctuation  {n_c, l_c, sigma_over_E, I_df}
    voronoi              {nu, p, k_fit, k_empirical, r2}
    clusters             {sizes, percolating {"x", "y", "z"}}

(each may hold further keys, e.g. n_contacts, CN_normalized, exact).
"""

from __future__ import annotations

import csv
import inspect
import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .._version import __version__
from ..errors import InputError
from ..structure import STRUCTURE, Structure

METHODS = (
    "coordination",
    "rdf",
    "bond_angles",
    "common_neighbors",
    "dihedral_angles",
    "straight_paths",
    "clusters",
    "pore_sizes",
    "density_fluctuation",
    "voronoi",
)
CONTACT_METHODS = {
    "coordination",
    "bond_angles",
    "common_neighbors",
    "dihedral_angles",
    "straight_paths",
    "clusters",
}


@dataclass
class Options:
    """Inputs of the suite (appendix A.1 general inputs plus per-method parameters).

    diameter: d0 [m] (None: from the radii); tolerance: contact tolerance; theta_c [deg],
    l_max: straight paths; pore_points: pore probe test points; nc_max: density fluctuation;
    rdf_r_max [d0], rdf_bins_per_diameter: g(r); angle_resolution [deg]: bond and dihedral
    angles; seed: random seed (pore probes); device: Warp device.
    """

    diameter: float | None = None
    tolerance: float = 0.01
    theta_c: float = 30.0
    l_max: int = 20
    pore_points: int = 1_000_000
    nc_max: int = 33
    rdf_r_max: float = 5.0
    rdf_bins_per_diameter: int = 50
    angle_resolution: float = 1.0
    seed: int = 0
    device: str = "auto"


def parse_methods(spec) -> list[str]:
    """'all' | 'a,b,..' | iterable of names -> the method names in suite order."""
    if spec is None or (isinstance(spec, str) and spec.strip().lower() == "all"):
        return list(METHODS)
    names = [s.strip().lower() for s in spec.split(",")] if isinstance(spec, str) else [str(s) for s in spec]
    names = [n.replace("-", "_") for n in names if n]
    bad = [n for n in names if n not in METHODS]
    if bad:
        raise InputError(f"unknown analysis method {bad[0]!r}: choose from all, {', '.join(METHODS)}")
    if not names:
        raise InputError("no analysis method selected")
    return [m for m in METHODS if m in names]


def _construct(cls, candidates: dict):
    """cls(**those candidates its constructor accepts)."""
    params = inspect.signature(cls.__init__).parameters
    if any(p.kind is p.VAR_KEYWORD for p in params.values()):
        return cls(**candidates)
    return cls(**{k: v for k, v in candidates.items() if k in params})


def make_method(name: str, opts: Options):
    """A configured analysis object for a method name."""
    from . import angles, clusters, common_neighbors, coordination, rdf, straight_paths

    base = {"tolerance": opts.tolerance, "diameter": opts.diameter, "device": opts.device}
    if name == "coordination":
        return coordination.Coordination(**base)
    if name == "rdf":
        return rdf.RDF(opts.rdf_r_max, opts.rdf_bins_per_diameter, opts.diameter, opts.device)
    if name == "bond_angles":
        return angles.BondAngles(**base, resolution=opts.angle_resolution)
    if name == "common_neighbors":
        return common_neighbors.CommonNeighbors(**base)
    if name == "dihedral_angles":
        return angles.DihedralAngles(**base, resolution=opts.angle_resolution)
    if name == "straight_paths":
        return straight_paths.StraightPaths(opts.theta_c, opts.l_max, **base)
    if name == "clusters":
        return clusters.Clusters(**base)
    cand = {"seed": opts.seed, "device": opts.device, "diameter": opts.diameter, "tolerance": opts.tolerance}
    if name == "pore_sizes":
        from .pores import PoreSizes

        return _construct(PoreSizes, {**cand, "n_points": opts.pore_points})
    if name == "density_fluctuation":
        from .density import DensityFluctuation

        return _construct(DensityFluctuation, {**cand, "nc_max": opts.nc_max})
    if name == "voronoi":
        from .voronoi import Voronoi

        return _construct(Voronoi, cand)
    raise InputError(f"unknown analysis method {name!r}")


def jsonable(o):
    """Plain JSON types; non-finite floats become None."""
    if isinstance(o, dict):
        return {str(k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return jsonable(o.tolist())
    if isinstance(o, (bool, np.bool_)):
        return bool(o)
    if isinstance(o, (int, np.integer)):
        return int(o)
    if isinstance(o, (float, np.floating)):
        v = float(o)
        return v if math.isfinite(v) else None
    if o is None or isinstance(o, str):
        return o
    return str(o)


def analyze(
    structure: Structure,
    methods="all",
    options: Options | None = None,
    *,
    structure_only: bool = True,
    progress: bool = False,
    label: str | None = None,
    keep: bool = False,
):
    """Run the suite; returns the report dict (and the method objects when keep=True)."""
    from ..device import resolve
    from .neighbors import contacts, mean_diameter

    opts = options or Options()
    names = parse_methods(methods)
    if not isinstance(structure, Structure):
        raise InputError("analyze expects a warpgel.Structure")
    s = structure
    if structure_only and np.any(structure.kind != STRUCTURE):
        s = structure.select(structure.kind == STRUCTURE)
    if s.n < 2:
        raise InputError(f"{label or 'structure'}: fewer than two structure particles to analyze")
    dev = resolve(opts.device)
    opts_run = Options(**{**asdict(opts), "device": dev})
    d0 = mean_diameter(s, opts.diameter)
    timings: dict[str, float] = {}
    out: dict = {}
    objects: dict = {}
    shared = None
    if any(n in CONTACT_METHODS for n in names):
        t0 = time.perf_counter()
        shared = contacts(s, opts.tolerance, opts.diameter, dev)
        timings["contacts"] = time.perf_counter() - t0
    it = names
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(names, desc=label or "analyze", unit="method", leave=False)
        it = bar
    for name in it:
        if bar is not None:
            bar.set_postfix_str(name)
        t0 = time.perf_counter()
        m = make_method(name, opts_run)
        if name in CONTACT_METHODS:
            m.compute(s, contacts=shared)
        else:
            m.compute(s)
        out[name] = jsonable(m.report())
        timings[name] = time.perf_counter() - t0
        objects[name] = m
    if bar is not None:
        bar.close()
    out["meta"] = _meta(structure, s, label, d0, opts, names, dev, timings)
    return (out, objects) if keep else out


def _meta(structure: Structure, s: Structure, label, d0: float, opts, names, dev, timings) -> dict:
    """The report's provenance: version, source, sizes, options, device, timings, units."""
    from ..device import describe

    return jsonable(
        {
            "warpgel_version": __version__,
            "source": structure.attrs.get("source", label),
            "label": label,
            "stack": structure.attrs.get("stack"),
            "n_particles": s.n,
            "n_total": structure.n,
            "box": s.box.L,
            "periodic": list(s.box.periodic),
            "volume_fraction": s.volume_fraction,
            "d0": d0,
            "diameter_given": opts.diameter is not None,
            "tolerance": opts.tolerance,
            "methods": names,
            "device": describe(dev),
            "seed": opts.seed,
            "timings_s": timings,
            "units": {
                "lengths": "particle diameters d0 (rdf r, density l_c)",
                "pore_sizes": "pore radii in units of the particle radius r0 = d0/2",
                "angles": "degrees",
            },
        }
    )


def write_report(path, report: dict) -> Path:
    from ..io.atomic import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        json.dump(jsonable(report), f, indent=1)
        f.write("\n")
    return path


def summary_row(report: dict) -> dict:
    """Scalar measures of one report, for the condensed table."""
    meta = report.get("meta", {})
    row = {
        "label": meta.get("label"),
        "source": meta.get("source"),
        "stack": meta.get("stack"),
        "n_particles": meta.get("n_particles"),
        "volume_fraction": meta.get("volume_fraction"),
        "d0": meta.get("d0"),
    }
    if "coordination" in report:
        c = report["coordination"]
        row.update(z_mean=c.get("mean"), z_std=c.get("std"), n_contacts=c.get("n_contacts"))
    if "common_neighbors" in report:
        for n, v in enumerate(report["common_neighbors"]["CN"][:6]):
            row[f"CN{n}"] = v
    if "straight_paths" in report:
        sp = report["straight_paths"]
        row.update(sp_theta_c=sp.get("theta_c"), sp_lambda=sp.get("lambda"), sp_r2=sp.get("r2"))
        row["sp_mean_length"] = sp.get("mean_length")
        for k, v in sp.get("at_least", {}).items():
            row[f"sp_at_least_{k}"] = v
    if "clusters" in report:
        cl = report["clusters"]
        row.update(n_clusters=cl.get("n_clusters"), largest_cluster=cl.get("largest"))
        for a, v in cl.get("percolating", {}).items():
            row[f"percolating_{a}"] = v
    if "pore_sizes" in report:
        p = report["pore_sizes"]
        row.update(pore_a=p.get("a"), pore_b=p.get("b"), pore_r2=p.get("r2"), I_ps=p.get("I_ps"))
    if "density_fluctuation" in report:
        row["I_df"] = report["density_fluctuation"].get("I_df")
    if "voronoi" in report:
        v = report["voronoi"]
        row.update(
            voronoi_k_fit=v.get("k_fit"), voronoi_k_empirical=v.get("k_empirical"), voronoi_r2=v.get("r2")
        )
    return row


def write_table(path, rows: list[dict]) -> Path:
    """CSV with one row per structure; columns are the union of the rows' keys."""
    from ..io.atomic import atomic_path

    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, restval="")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    return path


__all__ = [
    "CONTACT_METHODS",
    "METHODS",
    "Options",
    "analyze",
    "make_method",
    "parse_methods",
    "summary_row",
    "write_report",
    "write_table",
]
