"""Where a thesis-scale protocol step spends its time: kernels per step and their device time.

Builds the two protocols of issue 16's thesis-scale targets as their studies do, brings each
to the state the long part of its run is in, then measures

- the wall time per step of graph-replayed chunks (the protocol's own `sim.run` calls),
- the device time per step of every kernel over uncaptured steps (wp.ScopedTimer with
  TIMING_KERNEL; CUDA only), and the number of kernel launches per step,
- rebuilds per 1 000 steps.

Protocols (--protocol):

- ``bd``: Brownian coagulation, N = 8 000, Phi = 0.4, Psi0 = 15 mV, thesis recipe
  (presets/bd_thesis.toml): after the suspension stage (DLVO + Brownian integrator, bonding
  on), i.e. what `studies/bd_thesis.py --preset thesis --psi0 15` runs for ~1.2e6 steps.
- ``vem``: void expansion, N_S = 8 000, N_V = 4 000 (n = 0.5), `--quick`: after the blow-up
  and a few growth cycles (quick-min relaxation), i.e. what `studies/vem_thesis.py --quick
  --n 0.5` runs for ~4.6e5 steps.

``--bd-z Z`` first coagulates the BD suspension to Z bonds per particle (the 15 mV run ends at
5.2): the step of the run's later part, where contacts and bonds make the gathers longer.

    python benchmarks/protocol_profile.py --device cuda --protocol bd vem --json out.json
"""

from __future__ import annotations

import argparse
import json
import time

import warp as wp

from warpgel import device as wdev


def bd_sim(device: str, n: int, seed: int = 0, z: float = 0.0):
    from warpgel import presets
    from warpgel.protocols import BrownianCoagulation

    kw = dict(n_particles=n, phi=0.4, psi0=0.015, path="dI", ramp_time=0.05, device=device, seed=seed)
    kw.update(presets.load("bd", "thesis").values(kw))
    proto = BrownianCoagulation(**kw)
    st = proto.setup()
    proto.prepare(st)
    while 2.0 * st.sim.n_bonds / st.sim.n < z and not proto.advance(st):
        pass  # coagulate to z bonds per particle: the state of the run's later part
    return st.sim, st.plan["chunk"]


def vem_sim(device: str, ns: int, seed: int = 1, cycles: int = 3):
    from warpgel.protocols import VoidExpansion

    r_s = 0.25e-6  # the studies' structure radius [m]; r_V0 = 0.005 r_S as vem_thesis.py
    vem = VoidExpansion(
        ns=ns, n=0.5, phi=0.4, kn_s=1000.0, ks_s=1e-2, r_v0=0.005 * r_s, seed=seed, device=device
    )
    g = vem.setup()
    vem.prepare(g)
    for _ in range(cycles):
        vem.advance(g)
    return g.sim, 64


def kernels_per_step(sim, steps: int) -> tuple[dict, int]:
    """(ms per step of each kernel, launches per step) over `steps` uncaptured steps."""
    from dem_step import kernel_table  # this folder is on sys.path when run as a script

    graph = sim.use_graph
    sim.use_graph = False
    with wp.ScopedTimer("profile", print=False, synchronize=True, cuda_filter=wp.TIMING_KERNEL) as t:
        sim.run(steps)
    sim.use_graph = graph
    return kernel_table(t.timing_results, steps), round(len(t.timing_results) / steps)


def profile(name: str, device: str, steps: int, n: int = 8000, bd_z: float = 0.0) -> dict:
    t0 = time.perf_counter()
    sim, chunk = bd_sim(device, n, z=bd_z) if name == "bd" else vem_sim(device, n)
    setup_s = time.perf_counter() - t0
    sim.run(4 * chunk, chunk=chunk)  # capture
    wp.synchronize_device(device)
    r0 = sim.diagnostics.rebuilds
    t0 = time.perf_counter()
    sim.run(steps, chunk=chunk)
    wp.synchronize_device(device)
    wall = time.perf_counter() - t0
    rebuilds = sim.diagnostics.rebuilds - r0
    out = {
        "protocol": name,
        "n": sim.n,
        "device": wdev.describe(device),
        "setup_s": setup_s,
        "steps": steps,
        "us_per_step": 1e6 * wall / steps,
        "particle_steps_per_s": sim.n * steps / wall,
        "rebuilds_per_1000_steps": 1000.0 * rebuilds / steps,
        "bonds_per_particle": 2.0 * sim.n_bonds / sim.n,
    }
    if wp.get_device(device).is_cuda:
        ms, launches = kernels_per_step(sim, min(steps, 512))
        out["kernel_us_per_step"] = {k: 1e3 * v for k, v in ms.items()}
        out["kernel_us_total"] = 1e3 * sum(ms.values())
        out["launches_per_step"] = launches
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--protocol", nargs="+", choices=("bd", "vem"), default=["bd", "vem"])
    ap.add_argument("--steps", type=int, default=None, help="timed steps (default: 20 000 CUDA, 256 CPU)")
    ap.add_argument("--n", type=int, default=8000, help="N (BD) or N_S (VEM); the thesis: 8000")
    ap.add_argument(
        "--bd-z",
        type=float,
        default=0.0,
        help="bd: coagulate to this many bonds per particle first (0: suspension)",
    )
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    if args.steps is not None and args.steps < 1:
        ap.error(f"--steps must be >= 1, got {args.steps}")
    if args.n < 2:
        ap.error(f"--n must be >= 2, got {args.n}")
    dev = wdev.resolve(args.device)
    steps = args.steps or (20_000 if wp.get_device(dev).is_cuda else 256)
    rows = []
    for name in args.protocol:
        r = profile(name, dev, steps, args.n, args.bd_z)
        rows.append(r)
        print(
            f"{name}: N = {r['n']}, z_b = {r['bonds_per_particle']:.2f}, "
            f"{r['us_per_step']:.1f} us per step (graphs), "
            f"{r['particle_steps_per_s']:.3e} particle-steps/s, {r['rebuilds_per_1000_steps']:.2f} rebuilds "
            f"per 1000 steps, set-up {r['setup_s']:.1f} s on {r['device']}",
            flush=True,
        )
        if "kernel_us_per_step" in r:
            print(
                f"    kernels {r['kernel_us_total']:.1f} us per step in {r['launches_per_step']} launches: "
                + ", ".join(f"{k} {v:.2f}" for k, v in r["kernel_us_per_step"].items()),
                flush=True,
            )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
