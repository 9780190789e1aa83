"""Pore-probe throughput: nearest-surface distances of random test points (thesis sec. 5.2.1).

    python benchmarks/pore_probe.py --device cpu|cuda [--points 1000000] [--particles 8000]

Builds a disordered packing of monosized spheres (d0 = 0.5 um, volume fraction 0.4, random
centres pushed apart until overlaps are small) in a periodic cube, then times
  probe:   warpgel.analysis.pores.surface_distances on pre-drawn points (upload, hash-grid
           passes, fallback passes, download), and
  compute: PoreSizes(n_points).compute(structure) (drawing the points, probing, histogram,
           eq. 5.6 fit),
each after a warm-up run that compiles the kernels. Prints points per second and the device.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from scipy.spatial import cKDTree

from warpgel import Box, Structure
from warpgel.analysis.pores import PoreSizes, surface_distances
from warpgel.device import describe, resolve


def packing(n: int, phi: float, radius: float, seed: int) -> Structure:
    rng = np.random.default_rng(seed)
    L = (n * 4.0 / 3.0 * np.pi * radius**3 / phi) ** (1.0 / 3.0)
    x = rng.random((n, 3)) * L
    for _ in range(100):
        pairs = cKDTree(x, boxsize=L).query_pairs(2 * radius, output_type="ndarray")
        if pairs.size == 0:
            break
        d = x[pairs[:, 1]] - x[pairs[:, 0]]
        d -= L * np.round(d / L)
        dist = np.linalg.norm(d, axis=1)
        push = (0.5 * (2 * radius - dist) / dist)[:, None] * d
        dx = np.zeros_like(x)
        np.add.at(dx, pairs[:, 0], -push)
        np.add.at(dx, pairs[:, 1], push)
        x = np.mod(x + dx, L)
    return Structure(x, radius, Box(L))


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="auto", help="auto | cpu | cuda")
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--particles", type=int, default=8000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="also write the results to this file")
    args = ap.parse_args(argv)

    dev = resolve(args.device)
    s = packing(args.particles, 0.4, 0.25e-6, args.seed)
    pts = np.random.default_rng(args.seed + 1).random((args.points, 3)) * s.box.L

    surface_distances(s, pts[:1000], dev)  # compile
    probe = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        surface_distances(s, pts, dev)
        probe.append(time.perf_counter() - t)
    ps = PoreSizes(n_points=args.points, seed=args.seed, device=dev)
    ps.compute(s)
    full = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        ps.compute(s)
        full.append(time.perf_counter() - t)

    out = {
        "device": describe(dev),
        "particles": s.n,
        "points": args.points,
        "probe_s": min(probe),
        "probe_points_per_s": args.points / min(probe),
        "compute_s": min(full),
        "compute_points_per_s": args.points / min(full),
        "void_fraction": ps.void_fraction,
        "a": ps.a,
        "I_ps": ps.I_ps,
    }
    print(f"device   {out['device']}")
    print(f"system   {s.n} particles, phi 0.4, {args.points:.3g} test points")
    print(f"probe    {out['probe_s']:.4f} s   {out['probe_points_per_s']:.3e} points/s")
    print(
        f"compute  {out['compute_s']:.4f} s   {out['compute_points_per_s']:.3e} points/s (PoreSizes.compute)"
    )
    print(f"result   void fraction {ps.void_fraction:.4f}, a = {ps.a:.4f}, I_ps = {ps.I_ps:.4f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return out


if __name__ == "__main__":
    main()
