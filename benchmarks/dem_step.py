"""DEM step throughput: a bonded random packing with friction and damping.

Prints particle-steps per second and device bytes per particle for N = 8 000, 100 000 and
1 000 000 (choose with --sizes). Packing: a jittered simple cubic lattice with spacing just
under 2 r (Phi ~ 0.52, about 5-6 contacts per particle), every touching pair bonded
(thesis Table 8.1 strengths), friction 0.3, local damping 0.7, random initial velocities.

    python benchmarks/dem_step.py --device cuda --sizes 8000 100000 1000000
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import warp as wp

import warpgel as wg
from warpgel import device as wdev
from warpgel.engine import ContactModel, Simulation

R = 0.25e-6


def packing(n: int, seed: int = 0) -> wg.Structure:
    rng = np.random.default_rng(seed)
    side = round(n ** (1 / 3))
    a = 1.985 * R
    g = (np.arange(side) + 0.5) * a
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x += rng.normal(scale=0.01 * R, size=x.shape)
    return wg.Structure(x, R, wg.Box.cube(side * a))


def device_bytes(sim: Simulation) -> int:
    total = 0
    for v in vars(sim).values():
        if isinstance(v, wp.array):
            total += v.capacity
    total += sim._grid.nbytes  # cell list (counts + fixed-capacity id table)
    return total


def profile(sim: Simulation, device: str, reps: int = 50) -> dict:
    """Milliseconds per call of each stage, each timed alone (synchronised)."""
    from warpgel.engine import _kernels

    contacts, integ, _, _ = _kernels()

    def timed(fn):
        fn()
        wp.synchronize_device(device)
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        wp.synchronize_device(device)
        return 1e3 * (time.perf_counter() - t0) / reps

    def forces():
        wp.launch(
            contacts.contact_forces,
            sim.n,
            inputs=[
                sim.x,
                sim.v,
                sim.w,
                sim.radius,
                sim.kn,
                sim.ks,
                sim.cand,
                sim.count,
                sim.partner,
                sim.fs,
                sim.bond,
                sim.L,
                sim.periodic,
                sim._mat(),
            ],
            outputs=[sim.f, sim.t, sim.status],
            device=device,
        )

    def integrate():
        sim.launch_integrate(damping=0.7, dt=0.0)

    return {"contact_forces": timed(forces), "integrate": timed(integrate), "rebuild": timed(sim._rebuild)}


def bench(n: int, device: str, steps: int, chunk: int) -> dict:
    s = packing(n)
    model = ContactModel(
        kn=100.0, ks=10.0, friction=0.3, damping=0.7, bond_normal_strength=1e-4, bond_shear_strength=1e-6
    )
    sim = Simulation(s, model, device=device, capacity=16, contacts=12)
    nb = sim.install_bonds(tolerance=0.0)
    sim.velocities = np.random.default_rng(1).normal(scale=1e-3, size=(sim.n, 3))
    sim.run(2 * chunk, chunk=chunk)  # compile, capture, warm up
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    sim.run(steps, chunk=chunk)
    wp.synchronize_device(device)
    dt = time.perf_counter() - t0
    c = sim.contacts()
    parts = profile(sim, device) if wp.get_device(device).is_cuda else {}
    return {
        "kernel_ms": parts,
        "n": sim.n,
        "device": wdev.describe(device),
        "steps": steps,
        "seconds": dt,
        "particle_steps_per_s": sim.n * steps / dt,
        "bytes_per_particle": device_bytes(sim) / sim.n,
        "bonds_per_particle": 2 * nb / sim.n,
        "contacts_per_particle": 2 * len(c["i"]) / sim.n,
        "rebuilds": sim.diagnostics.rebuilds,
        "broken": sim.broken_bonds,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--sizes", type=int, nargs="+", default=[8000, 100_000, 1_000_000])
    ap.add_argument("--steps", type=int, default=None, help="timed steps (default by size)")
    ap.add_argument("--chunk", type=int, default=64, help="steps per captured CUDA graph")
    ap.add_argument("--json", default=None, help="write results here")
    args = ap.parse_args()
    dev = wdev.resolve(args.device)
    rows = []
    for n in args.sizes:
        steps = args.steps or (2000 if wp.get_device(dev).is_cuda else 50)
        rows.append(bench(n, dev, steps, args.chunk))
        r = rows[-1]
        print(
            f"N={r['n']:>9d}  {r['particle_steps_per_s']:.3e} particle-steps/s  "
            f"{r['bytes_per_particle']:.0f} B/particle  bonds/particle {r['bonds_per_particle']:.2f}  "
            f"contacts/particle {r['contacts_per_particle']:.2f}  "
            f"({r['steps']} steps in {r['seconds']:.2f} s, {r['rebuilds']} rebuilds) on {r['device']}",
            flush=True,
        )
        if r["kernel_ms"]:
            print(
                "    ms per call: " + ", ".join(f"{k} {v:.3f}" for k, v in r["kernel_ms"].items()), flush=True
            )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
