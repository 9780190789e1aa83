"""The tables, figures and fits of studies/ch8_table.py from its per-run rows.

    summarize(rows, args)   DIR/table.md, DIR/table.csv (one row per run), DIR/fig_8_6.png,
                            DIR/fig_8_4.png, DIR/summary.json

Rows at kn = 100 N/m are grouped by structure (family, thesis value): mean +- sample standard
deviation over the seeds. Eq. 8.6 is fitted twice: to the structure means (one point per
structure, as Fig. 8.6 shows them) and to every run. The HE/HO ratio of Fig. 8.4 is the
ratio of the seed means of G'p at 15 mV and 0 mV at each kn.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

MPA = 1e-6


def _ms(v) -> tuple[float, float, int]:
    v = np.asarray([x for x in v if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, 0
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else math.nan, int(v.size)


def _pm(m, s, digits=3) -> str:
    if not math.isfinite(m):
        return "–"
    return f"{m:.{digits}f}" + (f" ± {s:.{digits}f}" if math.isfinite(s) else "")


def groups(rows: list[dict]) -> dict:
    """(family, value) -> mean/sd/n of a, lam, G'p (three estimators) over the kn = 100 runs."""
    by = defaultdict(list)
    for r in rows:
        if r["kn"] == 100.0:
            by[(r["family"], r["value"])].append(r)
    out = {}
    for key, rs in by.items():
        g = {"n": len(rs), "seeds": sorted(r["seed"] for r in rs)}
        for name in ("a", "r2_a", "lam", "r2_lam"):
            g[name] = _ms(r.get(name) for r in rs)
        g["gp"] = _ms(r["G_prime_plateau"] * MPA for r in rs)
        g["gp_plate"] = _ms(r["G_prime_plateau_plate"] * MPA for r in rs)
        g["gp_spheres"] = _ms(r["G_prime_plateau_spheres"] * MPA for r in rs)
        g["tan_delta"] = _ms(r["G_double_prime"] / r["G_prime"] for r in rs)
        out[key] = g
    return out


def markdown(gr: dict, thesis82: dict, thesis83: dict, header: str) -> str:
    lines = [
        header,
        "",
        "| structure | a (thesis) | a | λ (thesis) | λ | G'p thesis [MPa] | G'p sample [MPa] "
        "| G'p plate [MPa] | G'p spheres [MPa] | tan δ | seeds |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    order = {"vem": 0, "bd": 1}
    for key in sorted(gr, key=lambda k: (order.get(k[0], 2), str(k[1]).zfill(8))):
        g = gr[key]
        names = {"vem": f"VEM N_V = {key[1]}", "bd": f"BD Ψ0 = {key[1]} mV"}
        name = names.get(key[0], f"{key[0]}: {key[1]}")
        t2 = thesis82.get(key, (math.nan,) * 4)
        t3 = thesis83.get(key, (math.nan, math.nan))
        cells = [
            name,
            _pm(t2[0], math.nan, 4),
            _pm(*g["a"][:2], 4),
            _pm(t2[2], math.nan, 2),
            _pm(*g["lam"][:2], 2),
            _pm(*t3, 3),
            _pm(*g["gp"][:2]),
            _pm(*g["gp_plate"][:2]),
            _pm(*g["gp_spheres"][:2]),
            _pm(*g["tan_delta"][:2], 3),
            ", ".join(map(str, g["seeds"])),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def bd_ends(rows: list[dict]) -> list[dict]:
    """The BD runs of the most homogeneous (lowest Psi0, HO) and most heterogeneous (HE) structure."""
    bd = [r for r in rows if r["family"] == "bd"]
    ends = {min(r["value"] for r in bd), max(r["value"] for r in bd)} if bd else set()
    return [r for r in bd if r["value"] in ends]


def calibration(rows: list[dict]) -> dict:
    """Fig. 8.4: G'p(kn) per BD end structure, linear fits, and the HE/HO ratio per kn."""
    by = defaultdict(list)
    for r in bd_ends(rows):
        by[(r["value"], r["kn"])].append(r["G_prime_plateau"])
    psis = sorted({p for p, _ in by})
    if len(psis) < 2:
        return {}
    lo, hi = psis[0], psis[-1]
    kns = sorted({k for p, k in by if p == lo} & {k for p, k in by if p == hi})
    ratio = {f"{k:g}": float(np.mean(by[(hi, k)]) / np.mean(by[(lo, k)])) for k in kns}
    fits = {}
    for p in (lo, hi):
        kn = np.array(kns)
        gp = np.array([np.mean(by[(p, k)]) for k in kns])
        if kn.size >= 2:
            slope, icpt = np.polyfit(kn, gp, 1)
            pred = slope * kn + icpt
            tot = float(np.sum((gp - gp.mean()) ** 2))
            r2 = 1 - float(np.sum((gp - pred) ** 2)) / tot if tot > 0 else 1.0
            fits[f"{p}"] = {"slope_Pa_per_N_m": float(slope), "intercept_Pa": float(icpt), "r2": r2}
    he = np.mean(by[(hi, 100.0)])
    extra = {
        r["value"]: float(he / r["G_prime_plateau"])
        for r in rows
        if r["family"] == "extra" and str(r["value"]).startswith(f"bd_{lo}_") and r["kn"] == 100.0
    }
    out = {"he_psi_mV": hi, "ho_psi_mV": lo, "kn": kns, "he_ho_ratio": ratio, "linear_fits": fits}
    return out | {"he_over_extra_ho": extra}


def eq86_fits(gr: dict, rows: list[dict]) -> dict:
    from warpgel.errors import InputError
    from warpgel.viz.fig_mechanics import fit_eq86

    out = {}
    means = [(g["a"][0], g["gp"][0]) for g in gr.values() if math.isfinite(g["a"][0])]
    runs = [(r["a"], r["G_prime_plateau"] * MPA) for r in rows if r["kn"] == 100.0 and r.get("a") is not None]
    for name, pts in (("structure_means", means), ("all_runs", runs)):
        try:
            f = fit_eq86([p[0] for p in pts], [p[1] for p in pts])
            out[name] = {k: float(v) for k, v in f.items()} | {"points": len(pts)}
        except InputError as e:
            out[name] = {"error": str(e), "points": len(pts)}
    return out


def figures(rows: list[dict], out: Path) -> dict:
    from warpgel.errors import InputError
    from warpgel.viz import fig_mechanics, style

    made = {}
    base = [r for r in rows if r["kn"] == 100.0 and r.get("report")]
    try:
        fig = fig_mechanics.gp_vs_a([r["shear_file"] for r in base], [r["report"] for r in base])
        made["fig_8_6"] = str(style.save(fig, out / "fig_8_6.png"))
    except InputError as e:
        made["fig_8_6"] = f"not drawn: {e}"
    cal = [r["shear_file"] for r in bd_ends(rows)]
    try:
        made["fig_8_4"] = str(style.save(fig_mechanics.gp_vs_kn(cal), out / "fig_8_4.png"))
    except InputError as e:
        made["fig_8_4"] = f"not drawn: {e}"
    return made


def summarize(rows: list[dict], args) -> dict:
    import ch8_table as t

    out = Path(args.out)
    rows = [r for r in rows if "error" not in r]
    gr = groups(rows)
    head = (
        f"# Thesis Tables 8.2 / 8.3 at N = {args.n} ({args.device}; {args.cycles} oscillations x "
        f"{args.steps_per_cycle} steps, kn = 100 N/m)"
    )
    (out / "table.md").write_text(markdown(gr, t.TABLE_8_2, t.TABLE_8_3, head))
    keys = sorted({k for r in rows for k in r})
    with open(out / "table.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(sorted(rows, key=lambda r: (r["family"], r["value"], r["seed"], r["kn"])))
    summary = {
        "n": args.n,
        "runs": len(rows),
        "structures": sorted({Path(r["input"]).name for r in rows}),
        "calibration": calibration(rows),
        "thesis_he_ho": t.THESIS_HE_HO,
        "eq86": eq86_fits(gr, rows),
        "thesis_eq86": t.THESIS_EQ86,
        "figures": figures(rows, out),
        "sphere_over_sample": _ms(r["G_prime_plateau_spheres"] / r["G_prime_plateau"] for r in rows),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=str))
    print((out / "table.md").read_text())
    print(json.dumps({k: summary[k] for k in ("calibration", "eq86", "sphere_over_sample")}, indent=1))
    return summary
