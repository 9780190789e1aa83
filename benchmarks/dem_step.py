"""DEM step throughput: a bonded random packing with friction and damping.

Prints particle-steps per second and device bytes per particle for N = 8 000, 100 000 and
1 000 000 (choose with --sizes). Packing (--packing):

- ``random`` (default): N spheres placed uniformly at random in a periodic cube at Phi = 0.55
  with radius r/5, grown to r in 5 steps with a quick-min relaxation after each (the VEM
  blow-up, thesis sec. 6.2.1); pairs closer than 1.01 (r_i + r_j) bonded: ~5 bonds per
  particle. Particle ids are in placement order, i.e. spatially random, as in a generated
  structure: the memory access pattern of real runs. ``--sort`` renumbers them in Morton
  order of 2r cells (what a spatial sort would buy).
- ``lattice``: a jittered simple cubic lattice with spacing just under 2 r (Phi ~ 0.52, 6
  contacts, ~5 bonds per particle), ids in lattice order (best-case memory locality).

Then: friction 0.3, local damping 0.7, bond strengths 1e-4 / 1e-6 N, random initial velocities.
``--resort`` re-sorts the device arrays along a Morton curve before timing (ids stay labels:
what Simulation(resort=k) does during a run); ``--no-fuse`` times the contact gather and the
integrator as two kernels instead of one on CUDA (bit-identical either way; the CPU never
fuses by default: Simulation.fuse).

    python benchmarks/dem_step.py --device cuda --sizes 8000 100000 1000000 [--packing lattice]

Old and new engine side by side on the same packing: benchmarks/engine_compare.py.
"""

from __future__ import annotations

import argparse
import json
import re
import time

import numpy as np
import warp as wp

import warpgel as wg
from warpgel import device as wdev
from warpgel import placement
from warpgel.engine import ContactModel, Simulation
from warpgel.ordering import morton_order

R = 0.25e-6


def random_packing(n: int, device: str, phi: float = 0.55, seed: int = 0, stages: int = 5, sort=False):
    """Random packing by radius growth with quick-min relaxations; returns (structure, info)."""
    from warpgel.protocols.relax import Relax

    L = (n * 4.0 / 3.0 * np.pi * R**3 / phi) ** (1.0 / 3.0)
    s = wg.Structure(placement.uniform(n, L, seed), R / stages, wg.Box.cube(L))
    sim = Simulation(s, ContactModel(kn=100.0, ks=10.0, damping=0.7), device=device, capacity=16, contacts=12)
    relax = Relax(mode="quickmin", force_ratio=None, overlap=2e-3, max_steps=4000, length=R)
    steps = 0
    for k in range(1, stages + 1):
        sim.set_radii(np.full(n, R * k / stages))
        steps += relax.run(sim).steps
    c = sim.contacts()
    ov = float(np.max(c["overlap"], initial=0.0)) / R
    info = {"phi": phi, "generation_steps": steps, "overlap_max_r": ov, "sorted": sort}
    x = sim.positions
    if sort:
        x = x[morton_order(x, s.box, 2 * R)]
    return wg.Structure(x, R, s.box), info


def packing(n: int, seed: int = 0) -> wg.Structure:
    rng = np.random.default_rng(seed)
    side = round(n ** (1 / 3))
    a = 1.985 * R
    g = (np.arange(side) + 0.5) * a
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x += rng.normal(scale=0.01 * R, size=x.shape)
    return wg.Structure(x, R, wg.Box.cube(side * a))


def device_bytes(sim: Simulation) -> int:
    """Bytes of the engine's device arrays (state, pair table and slot rows, candidate rows,
    status) and its cell list."""
    seen = {}
    for part in (sim.state, sim.table, sim.neighbors, sim.status):
        for v in vars(part).values():
            if isinstance(v, wp.array):
                seen[id(v)] = v.capacity
    return sum(seen.values()) + sim.neighbors.grid.nbytes  # + cell list (counts + id table)


def profile(sim: Simulation, device: str, reps: int = 50) -> dict:
    """Milliseconds per call of each stage, each timed alone (synchronised)."""
    from dataclasses import replace

    from warpgel.engine import DampedLeapfrog
    from warpgel.engine.contacts import contact_forces, pair_pass

    ctx = sim.ctx
    frozen = replace(ctx, dt=0.0)  # an integration step that moves nothing
    spare = sim.state.spare_positions()

    def timed(fn):
        fn()
        wp.synchronize_device(device)
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        wp.synchronize_device(device)
        return 1e3 * (time.perf_counter() - t0) / reps

    def forces():
        contact_forces(ctx, serial=sim.serial)  # the engine's form (one loop on the CPU)

    def integrate():
        DampedLeapfrog(damping=0.7).apply(frozen)

    def fused():
        DampedLeapfrog(damping=0.7).fuse(frozen, spare)

    return {
        "contact_forces": timed(forces),
        "pair_pass": timed(lambda: pair_pass(ctx)),
        "integrate": timed(integrate),
        "gather_integrate": timed(fused),
        "rebuild": timed(sim._rebuild),
    }


def profiler_window(sim: Simulation, device: str) -> None:
    """Each kernel of one bonded step once, between cuProfilerStart and cuProfilerStop (the
    CUDA driver's, through ctypes), for `ncu --profile-from-start off`: Nsight Compute then
    sees the step of the measured packing, not the quick-min steps that made it, and no graph
    (it cannot profile the kernel nodes of the engine's graphs)."""
    import ctypes
    from dataclasses import replace

    from warpgel.engine import DampedLeapfrog
    from warpgel.engine.contacts import contact_forces, pair_pass

    cuda = ctypes.CDLL("libcuda.so.1")
    ctx = replace(sim.ctx, dt=0.0)  # steps that move nothing
    wp.synchronize_device(device)
    cuda.cuProfilerStart()
    contact_forces(ctx, serial=sim.serial)  # pair_forces + gather_contacts
    DampedLeapfrog(damping=0.7).apply(ctx)  # integrate
    pair_pass(ctx)
    DampedLeapfrog(damping=0.7).fuse(ctx, sim.state.spare_positions())  # the fused gather_damped
    wp.synchronize_device(device)
    cuda.cuProfilerStop()


def kernel_table(timing_results, per: int) -> dict:
    """Milliseconds per `per` (steps, rebuilds) of each kernel of CUDA kernel timer results
    (wp.ScopedTimer(cuda_filter=wp.TIMING_KERNEL)), by kernel key, largest first."""
    out: dict[str, float] = {}
    for r in timing_results:
        name = re.sub(r"_[0-9a-f]{6,}$", "", r.name.removeprefix("forward kernel "))  # kernel key
        out[name] = out.get(name, 0.0) + r.elapsed / per
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def rebuild_kernels(sim: Simulation, reps: int = 20) -> dict:
    """Milliseconds per rebuild of each kernel of a neighbour rebuild, largest first: CUDA
    kernel timers on a GPU; on the CPU, where a launch returns when its kernel is done, the
    wall time of each launch."""
    sim._rebuild()
    out: dict[str, float] = {}
    if wp.get_device(sim.device).is_cpu:
        launch = wp.launch

        def timed(kernel, *a, **kw):
            t0 = time.perf_counter()
            launch(kernel, *a, **kw)
            out[kernel.key] = out.get(kernel.key, 0.0) + 1e3 * (time.perf_counter() - t0) / reps

        wp.launch = timed
        try:
            for _ in range(reps):
                sim._rebuild()
        finally:
            wp.launch = launch
        return dict(sorted(out.items(), key=lambda kv: -kv[1]))
    with wp.ScopedTimer("rebuild", print=False, synchronize=True, cuda_filter=wp.TIMING_KERNEL) as t:
        for _ in range(reps):
            sim._rebuild()
    return kernel_table(t.timing_results, reps)


def bench(
    n: int,
    device: str,
    steps: int,
    chunk: int,
    kind: str = "random",
    sort: bool = False,
    resort: bool = False,
    fuse: bool | None = None,
    window: bool = False,
) -> dict:
    t0 = time.perf_counter()
    if kind == "random":
        s, info = random_packing(n, device, sort=sort)
    else:
        s, info = packing(n), {"phi": None}
    info["generation_s"] = time.perf_counter() - t0
    model = ContactModel(
        kn=100.0, ks=10.0, friction=0.3, damping=0.7, bond_normal_strength=1e-4, bond_shear_strength=1e-6
    )
    sim = Simulation(s, model, device=device, capacity=16, contacts=12)
    if fuse is not None:
        sim.fuse = fuse  # default: fused on CUDA, not on the CPU (Simulation.fuse)
    nb = sim.install_bonds(eps=0.01 if kind == "random" else 0.0)
    sim.velocities = np.random.default_rng(1).normal(scale=1e-3, size=(sim.n, 3))
    if resort:
        sim.resort()
    sim.run(2 * chunk, chunk=chunk)  # compile, capture, warm up
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    sim.run(steps, chunk=chunk)
    wp.synchronize_device(device)
    dt = time.perf_counter() - t0
    c = sim.contacts()
    nbytes = device_bytes(sim)  # before the profile, which allocates the fused step's buffer
    cuda = wp.get_device(device).is_cuda
    parts = profile(sim, device) if cuda else {}
    if cuda and window:
        profiler_window(sim, device)
    return {
        "kernel_ms": parts,
        "rebuild_kernel_ms": rebuild_kernels(sim, 20 if cuda else 3),
        "packing": kind,
        **info,
        "resorted": resort,
        "fused": sim.fuse,
        "n": sim.n,
        "device": wdev.describe(device),
        "steps": steps,
        "seconds": dt,
        "particle_steps_per_s": sim.n * steps / dt,
        "bytes_per_particle": nbytes / sim.n,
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
    ap.add_argument("--packing", choices=("random", "lattice"), default="random", help="see the docstring")
    ap.add_argument("--sort", action="store_true", help="random packing: ids in Morton order of cells")
    ap.add_argument("--resort", action="store_true", help="re-sort the device arrays before timing")
    ap.add_argument("--no-fuse", action="store_true", help="gather and integrator as two kernels")
    ap.add_argument("--json", default=None, help="write results here")
    ap.add_argument(
        "--profiler-window",
        action="store_true",
        help="CUDA: a step's kernels for ncu --profile-from-start off",
    )
    args = ap.parse_args()
    dev = wdev.resolve(args.device)
    rows = []
    for n in args.sizes:
        steps = args.steps or (2000 if wp.get_device(dev).is_cuda else 50)
        fuse = False if args.no_fuse else None
        opts = (args.packing, args.sort, args.resort, fuse, args.profiler_window)
        rows.append(bench(n, dev, steps, args.chunk, *opts))
        r = rows[-1]
        name = r["packing"] + (" sorted" if r.get("sorted") else "") + (" resorted" if args.resort else "")
        print(
            f"{name:<14} N={r['n']:>9d}  {r['particle_steps_per_s']:.3e} particle-steps/s  "
            f"{r['bytes_per_particle']:.0f} B/particle  bonds/particle {r['bonds_per_particle']:.2f}  "
            f"contacts/particle {r['contacts_per_particle']:.2f}  "
            f"({r['steps']} steps in {r['seconds']:.2f} s, {r['rebuilds']} rebuilds) on {r['device']}",
            flush=True,
        )
        if r["kernel_ms"]:
            print(
                "    ms per call: " + ", ".join(f"{k} {v:.3f}" for k, v in r["kernel_ms"].items()), flush=True
            )
        if r["rebuild_kernel_ms"]:
            parts = r["rebuild_kernel_ms"]
            print(
                f"    rebuild kernels, ms ({sum(parts.values()):.3f} in all): "
                + ", ".join(f"{k} {v:.3f}" for k, v in parts.items()),
                flush=True,
            )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
