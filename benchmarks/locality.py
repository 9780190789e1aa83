"""Locality over a long run: does a Brownian suspension keep its speed as particles wander?

N spheres of diameter d0 = 0.5 um in water at 293 K (Phi = 0.3 by default), overdamped
Langevin steps (engine.BrownianIntegrator) with the repulsive contact law of the BD protocol
(pair stiffness K = gamma / (16 dt): warpgel/protocols/coagulation/setup.py), no DLVO term
(with bonding the particles would gel and stop wandering). They start on a simple cubic
lattice at Phi with random vacancies and jitter (no overlap; it melts within the first
window), ids in Morton order of d0 cells as the generators number them at N >= 1e5
(warpgel/ordering.py; `--order random` for a random numbering).

Time is compressed: dt is chosen so that a free particle diffuses `--travel` diameters (RMS,
sqrt(6 D t)) over the run. At 2e4 steps and 4 d0 the RMS step is 0.028 d0 (14 nm), ~15x that
of a DLVO-resolved thesis run (~1 nm = 0.1 / kappa, where 2 d0 take ~1e6 steps). The skin is
the protocol's rule (setup.rebuild_skin) for a rebuild every `--rebuild-steps` steps.

Two runs of S steps from the same state and seed, timed in W windows (device synchronised
before the clock is read): `resort=0` (never) and `resort=K` (a Morton re-sort every K
neighbour rebuilds, ids kept as labels: warpgel/engine/resort.py; default: the rebuilds in
which particles diffuse one diameter, i.e. one Morton cell). Per window: particle-steps/s,
us per step, the RMS displacement [d0], rebuilds, re-sorts (and their host seconds), and the
locality of storage order over the pair table (every candidate pair of the last rebuild, in
storage indices): the fraction of pairs stored in the same 32-particle block (one CUDA
warp's threads; 31 / (N - 1) for a random order), the median storage-index distance, and
the fraction a re-sort now would give. Last: whether the final positions (id order) of the
two runs are bit-identical (a re-sort changes no result: docs/engine.md).

    python benchmarks/locality.py --device cpu --n 4000 --steps 4000
    python benchmarks/locality.py --device cuda --n 1000000 --steps 20000 --windows 10
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import time
from pathlib import Path

import numpy as np
import warp as wp

import warpgel as wg
from warpgel import device as wdev
from warpgel.engine import BrownianIntegrator, diffusion_coefficient
from warpgel.ordering import morton_order
from warpgel.protocols.coagulation import setup as bd

D0 = 0.5e-6  # particle diameter [m]
BLOCK = 32  # threads of a CUDA warp


def suspension(n: int, phi: float, seed: int = 0, order: str = "morton") -> wg.Structure:
    """n spheres of diameter D0 at volume fraction phi in a periodic cube: n random sites of
    the smallest simple cubic lattice with >= n sites, jittered by up to (a - D0) / 2 per axis
    (no overlap), ids in Morton order of D0 cells (or a random order)."""
    rng = np.random.default_rng(seed)
    L = (n * math.pi * D0**3 / (6.0 * phi)) ** (1.0 / 3.0)
    m = math.ceil(n ** (1.0 / 3.0) - 1e-9)
    a = L / m
    if a <= D0:
        raise ValueError(f"Phi = {phi} is too dense for a lattice start (at most pi / 6 at N = m^3)")
    g = (np.arange(m) + 0.5) * a
    sites = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x = sites[np.sort(rng.choice(len(sites), n, replace=False))]
    x += rng.uniform(-0.5, 0.5, x.shape) * (a - D0)
    box = wg.Box.cube(L)
    x = x[morton_order(x, box, D0)] if order == "morton" else x[rng.permutation(n)]
    return wg.Structure(x, 0.5 * D0, box)


def settings(n: int, steps: int, travel: float, rebuild_steps: int) -> dict:
    """dt [s] for an RMS free diffusion of `travel` d0 in `steps` steps, the skin [m] for a
    rebuild every ~rebuild_steps steps, and the default re-sort interval [rebuilds]."""
    D = diffusion_coefficient(0.5 * D0)
    dt = (travel * D0) ** 2 / (6.0 * D * steps)
    skin = bd.rebuild_skin(D, dt, n, steps=rebuild_steps, minimum=0.1 * D0)
    per_d0 = D0**2 / (6.0 * D * dt)  # steps to diffuse one diameter (RMS)
    return {
        "dt": dt,
        "skin": skin,
        "diffusion": D,
        "rms_step_d0": math.sqrt(6.0 * D * dt) / D0,
        "resort": max(1, round(per_d0 / rebuild_steps)),
    }


def build(s: wg.Structure, dt: float, skin: float, resort: int, device: str, seed: int):
    """The BD Simulation of the module docstring."""
    a = 0.5 * D0
    sim = bd.simulation(s, dt=dt, bond_k=bd.bond_stiffness(dt, a), skin=skin, device=device, seed=seed)
    sim.integrator = BrownianIntegrator(sim, seed=seed)
    sim.resort_every = int(resort)
    return sim


def locality(sim) -> dict:
    """Storage-order locality of the pair table's pairs (module docstring)."""
    a, b = sim.table.pair_a.numpy(), sim.table.pair_b.numpy()
    a, b = a[a >= 0].astype(np.int64), b[a >= 0].astype(np.int64)  # storage indices
    cell = 2.0 * float(sim.state.radius.numpy().max())  # what resort() sorts by
    new = np.empty(sim.n, dtype=np.int64)
    new[morton_order(sim.state.x.numpy(), sim.box, cell)] = np.arange(sim.n)
    return {
        "same_warp": float(np.mean(a // BLOCK == b // BLOCK)),
        "median_gap": float(np.median(b - a)),
        "same_warp_resorted": float(np.mean(new[a] // BLOCK == new[b] // BLOCK)),
        "pairs_per_particle": len(a) / sim.n,
    }


def _timed_resorts(sim) -> list[float]:
    """Host seconds of every re-sort the run does (the engine calls sim.resort())."""
    log: list[float] = []
    inner = sim.resort

    def resort():
        t0 = time.perf_counter()
        inner()
        log.append(time.perf_counter() - t0)

    sim.resort = resort
    return log


def _timed_run(sim, steps: int, device: str, chunk: int) -> float:
    """Seconds of sim.run(steps), the device synchronised on both ends."""
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    sim.run(steps, chunk=chunk)
    wp.synchronize_device(device)
    return time.perf_counter() - t0


def run(s, cfg, *, steps, windows, resort, device, seed=0, chunk=64, echo=None):
    """One run of `steps` steps in `windows` windows with the settings `cfg`; returns
    (rows, sim): row 0 is the start, then one row per window (module docstring)."""
    echo = echo or (lambda row: None)
    sim = build(s, cfg["dt"], cfg["skin"], resort, device, seed)
    resorts = _timed_resorts(sim)
    sim.update_neighbors()
    x_prev, u = sim.positions, np.zeros((sim.n, 3))
    rows = [{"step": 0, "rms_d0": 0.0, **locality(sim)}]
    echo(rows[0])
    edges = np.linspace(0, steps, windows + 1).round().astype(int)
    for k0, k1 in zip(edges[:-1], edges[1:], strict=True):
        k, r0, n0 = int(k1 - k0), sim.diagnostics.rebuilds, len(resorts)
        sec = _timed_run(sim, k, device, chunk)
        x = sim.positions
        u += s.box.minimum_image(x - x_prev)  # unwrapped displacement (a window moves < L / 2)
        x_prev = x
        rows.append(
            {
                "step": int(k1),
                "seconds": sec,
                "particle_steps_per_s": sim.n * k / sec,
                "us_per_step": 1e6 * sec / k,
                "rms_d0": float(np.sqrt(np.mean(np.sum(u * u, axis=1)))) / D0,
                "rebuilds": sim.diagnostics.rebuilds - r0,
                "resorts": len(resorts) - n0,
                "resort_s": float(sum(resorts[n0:])),
                **locality(sim),
            }
        )
        echo(rows[-1])
    return rows, sim


def compare(s, cfg, *, steps, windows, resort, device, seed=0, save=None) -> dict:
    """The same run never re-sorted and re-sorted every `resort` rebuilds, and whether their
    final positions (id order) are bit-identical; `save(out)` after each run."""
    out = {"n": s.n, "steps": steps, "windows": windows, "resort": int(resort), **cfg, "modes": {}}
    final = {}
    for tag, every in (("never", 0), (f"every {resort}", int(resort))):
        rows, sim = run(
            s, cfg, steps=steps, windows=windows, resort=every, device=device, seed=seed,
            echo=lambda r, tag=tag: print(_line(tag, r), flush=True),
        )  # fmt: skip
        out["modes"][tag] = rows
        final[tag] = np.ascontiguousarray(sim.positions)
        if save:
            save(out)
    xa, xb = final.values()
    out["positions_sha256"] = {t: hashlib.sha256(x.tobytes()).hexdigest() for t, x in final.items()}
    out["bit_identical"] = bool(np.array_equal(xa, xb))
    out["max_abs_diff_d0"] = float(np.max(np.abs(s.box.minimum_image(xb - xa)))) / D0
    return out


def _line(tag: str, r: dict) -> str:
    line = f"  {tag:<9} step {r['step']:>7d}  rms {r['rms_d0']:5.2f} d0"
    if "seconds" in r:
        line += (
            f"  {r['particle_steps_per_s']:.3e} p-steps/s {r['us_per_step']:8.1f} us/step"
            f" {r['seconds']:7.2f} s"
            f"  {r['rebuilds']:3d} rebuilds {r['resorts']:2d} re-sorts ({r['resort_s']:.2f} s)"
        )
    return line + (
        f"  same warp {r['same_warp']:.3f} (re-sorted {r['same_warp_resorted']:.3f}),"
        f" median gap {r['median_gap']:.0f}"
    )


def _summary(out: dict) -> None:
    for tag, rows in out["modes"].items():
        w = rows[1:]
        rate = out["n"] * out["steps"] / sum(r["seconds"] for r in w)
        print(
            f"{tag:<9} {rate:.3e} p-steps/s over the run (windows {w[0]['particle_steps_per_s']:.3e} -> "
            f"{w[-1]['particle_steps_per_s']:.3e}), same warp {rows[0]['same_warp']:.3f} -> "
            f"{w[-1]['same_warp']:.3f}, {sum(r['resorts'] for r in w)} re-sorts "
            f"({sum(r['resort_s'] for r in w):.2f} s host)"
        )
    same, diff = out["bit_identical"], out["max_abs_diff_d0"]
    print(f"final positions in id order bit-identical: {same} (max |dx| {diff:.3g} d0)", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--windows", type=int, default=10)
    ap.add_argument("--phi", type=float, default=0.3)
    ap.add_argument("--resort", type=int, default=None, help="re-sort every K rebuilds (default: one d0)")
    ap.add_argument("--travel", type=float, default=4.0, help="RMS free diffusion over the run [d0]")
    ap.add_argument("--rebuild-steps", type=int, default=20, help="steps between rebuilds (sets the skin)")
    ap.add_argument("--order", choices=("morton", "random"), default="morton", help="ids at the start")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    dev = wdev.resolve(a.device)
    cfg = settings(a.n, a.steps, a.travel, a.rebuild_steps)
    k = cfg["resort"] if a.resort is None else a.resort
    print(
        f"N = {a.n}, Phi = {a.phi}, ids {a.order}, {a.steps} steps in {a.windows} windows on "
        f"{wdev.describe(dev)}: dt = {cfg['dt']:.3g} s (RMS step {cfg['rms_step_d0']:.4f} d0), "
        f"skin {cfg['skin'] / D0:.3f} d0, re-sort every {k} rebuilds",
        flush=True,
    )
    warm = suspension(min(a.n, 2000), a.phi, a.seed, a.order)  # compile every kernel module first
    run(warm, cfg, steps=256, windows=1, resort=1, device=dev, seed=a.seed)
    s = suspension(a.n, a.phi, a.seed, a.order)
    meta = {"phi": a.phi, "order": a.order, "travel_d0": a.travel, "device": wdev.describe(dev)}
    save = (lambda out: Path(a.json).write_text(json.dumps({**meta, **out}, indent=1))) if a.json else None
    out = compare(s, cfg, steps=a.steps, windows=a.windows, resort=k, device=dev, seed=a.seed, save=save)
    _summary(out)
    if save:
        save(out)


if __name__ == "__main__":
    main()
