"""`warpgel demo`: a small engine demo — a random packing relaxes, gets bonded, is stored."""

from __future__ import annotations

import time


def register(sub):
    from ..cli import add_common

    p = sub.add_parser("demo", help="relax and bond a small random packing, write an HDF5 file")
    p.add_argument("-o", "--output", default="demo.h5", help="output HDF5 file (default demo.h5)")
    p.add_argument("--n", type=int, default=2000, help="number of particles (default 2000)")
    p.add_argument("--phi", type=float, default=0.45, help="volume fraction (default 0.45)")
    add_common(p)
    p.set_defaults(func=run)


def run(args) -> int:
    import numpy as np
    from tqdm import tqdm

    import warpgel as wg
    from warpgel.engine import ContactModel, Simulation
    from warpgel.errors import InputError
    from warpgel.io import hdf5

    if args.n < 2:
        raise InputError("--n must be at least 2")
    if not 0 < args.phi < 0.64:
        raise InputError(f"--phi must be in (0, 0.64), got {args.phi}")
    r = 0.25e-6
    rng = np.random.default_rng(args.seed)
    L = r * (4 * np.pi * args.n / (3 * args.phi)) ** (1 / 3)
    s = wg.Structure(rng.uniform(0, L, (args.n, 3)), r, wg.Box.cube(L))
    model = ContactModel(
        kn=1e3, ks=1e2, friction=0.3, damping=0.7, bond_normal_strength=1e-4, bond_shear_strength=1e-6
    )
    sim = Simulation(s, model, device=args.device, seed=args.seed)
    t0 = time.perf_counter()
    series = {"step": [], "kinetic_energy": [], "strain_energy": [], "unbalanced_force_ratio": []}
    block = 200
    for _ in tqdm(range(40), desc="relax", disable=args.no_progress, unit="block"):
        sim.run(block)
        series["step"].append(sim.step_count)
        series["kinetic_energy"].append(sum(sim.kinetic_energy()))
        series["strain_energy"].append(sim.strain_energy())
        series["unbalanced_force_ratio"].append(sim.unbalanced_force_ratio())
        if series["unbalanced_force_ratio"][-1] < 1e-2:
            break
    nb = sim.install_bonds(tolerance=0.01)
    z = sim.coordination(tolerance=0.01)
    out = hdf5.write(
        args.output,
        sim.structure(),
        params=sim.info(),
        series=series,
        results={"n_bonds": nb, "z": z, "steps": sim.step_count, "wall_time_s": time.perf_counter() - t0},
        device=sim.device,
        seed=args.seed,
    )
    print(
        f"relaxed {sim.n} particles in {sim.step_count} steps on {sim.info()['device']}: "
        f"unbalanced force ratio {series['unbalanced_force_ratio'][-1]:.3g}, z = {z:.2f}, {nb} bonds -> {out}"
    )
    return 0
