"""Oscillatory-shear throughput: warpgel.protocols.OscillatoryShear on a bonded structure.

Either a structure file (`--input`, e.g. a chapter-8 structure at N = 8000 from
studies/ch8_structures.py) or a random packing of N particles at Phi (uniform placement
relaxed by quick-min) is prepared as in thesis sec. 8.2.2 (bonds within (1 + eps)(r_i + r_j),
steepest descent), cut into the rheometer of Fig. 8.2 (plates of 3 diameters) and sheared:
`--cycles` oscillations at `--steps-per-cycle`, 64 samples per cycle, 5 measurement spheres,
Table 8.1 parameters (kn = 100 N/m, ks = kn/10, alpha = 0.9). Prints one JSON object with
the timing of each phase (preparation, shear; the shear time is the goal's number) and the
moduli.

    python benchmarks/shear_step.py --device cpu --n 400 --cycles 10 --steps-per-cycle 4000
    python benchmarks/shear_step.py --device cuda --input bd_14_s0.h5 --cycles 10 --steps-per-cycle 40000
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import warpgel as wg
from warpgel.engine import ContactModel, Simulation
from warpgel.protocols import OscillatoryShear
from warpgel.protocols.relax import Relax

R = 0.25e-6


def random_packing(n: int, phi: float, seed: int, device: str):
    model = ContactModel(kn=100.0, ks=10.0, damping=0.9)
    rng = np.random.default_rng(seed)
    L = R * (4 * np.pi * n / (3 * phi)) ** (1 / 3)
    sim = Simulation(wg.Structure(rng.uniform(0, L, (n, 3)), R, wg.Box.cube(L)), model, device=device)
    Relax(mode="quickmin", overlap=1e-3, force_ratio=None, max_steps=20_000).run(sim)
    return sim.structure()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--input", default=None, help="structure file (default: a random packing)")
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--phi", type=float, default=0.55)
    ap.add_argument("--eps", type=float, default=None, help="bond tolerance (0.05 packing, 0.01 file)")
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--steps-per-cycle", type=int, default=4000)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    t0 = time.perf_counter()
    s = None if a.input else random_packing(a.n, a.phi, a.seed, a.device)
    t1 = time.perf_counter()
    eps = a.eps if a.eps is not None else (0.01 if a.input else 0.05)
    kw = {"eps": eps, "prepare_steps": 20_000 if a.input else 3000}  # the packing: as in tests/mechanics
    proto = OscillatoryShear(
        input=a.input, prepare=True, cycles=a.cycles, steps_per_cycle=a.steps_per_cycle, device=a.device, **kw
    )
    stamps = {}
    proto.subscribe(lambda ev: stamps.setdefault(ev.kind, time.perf_counter()))
    res = proto.run(structure=s)
    t3 = time.perf_counter()
    shear_s = t3 - stamps["start"]  # from the first step to the result (setup excluded)
    r = res.results
    steps = a.cycles * a.steps_per_cycle
    n_total = int(r["n_sample"] + r["n_plate"])
    out = {
        "device": res.device,
        "input": a.input,
        "n_sample": int(r["n_sample"]),
        "n_total": n_total,
        "h_over_d": r["h"] / (2 * float(res.structure.radii.max())),
        "packing_s": t1 - t0,
        "prepare_and_build_s": r["wall_time_setup"],
        "shear_s": shear_s,
        "steps": steps,
        "us_per_step": 1e6 * shear_s / steps,
        "particle_steps_per_s": steps * n_total / shear_s,
        **{k: v for k, v in r.items() if not isinstance(v, str)},
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
