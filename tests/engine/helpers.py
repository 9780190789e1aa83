"""Small builders shared by the engine tests."""

import numpy as np

import warpgel as wg

R = 0.25e-6  # m, thesis particle radius
RHO = 3690.0  # kg/m^3


def mass(r=R, rho=RHO):
    return rho * 4.0 / 3.0 * np.pi * r**3


def lattice_gas(n_side=10, spacing=2.4, r=R, seed=0, speed=1e-3):
    """Simple cubic lattice (spacing in radii) in a periodic box with random velocities."""
    rng = np.random.default_rng(seed)
    a = spacing * r
    g = (np.arange(n_side) + 0.5) * a
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    box = wg.Box.cube(n_side * a)
    v = rng.normal(size=x.shape) * speed
    v -= v.mean(axis=0)
    return wg.Structure(x, r, box), v


def random_packing(n=300, phi=0.3, r=R, seed=0, periodic=True):
    """Random positions (overlapping) in a cube of the given nominal volume fraction."""
    rng = np.random.default_rng(seed)
    L = r * (4 * np.pi * n / (3 * phi)) ** (1 / 3)
    return wg.Structure(rng.uniform(0, L, (n, 3)), r, wg.Box.cube(L, periodic))


def brute_pairs(structure, scale=1.0):
    """All pairs with centre distance < scale (r_i + r_j), minimum image."""
    x, r, box = structure.positions, structure.radii, structure.box
    out = set()
    for i in range(len(x)):
        d = np.linalg.norm(box.minimum_image(x[i + 1 :] - x[i]), axis=1)
        for j in np.flatnonzero(d < scale * (r[i] + r[i + 1 :])):
            out.add((i, i + 1 + int(j)))
    return out


def benchmark(name: str):
    """benchmarks/<name>.py as a module (its builders and measurements)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def sheared_bonded(n: int, device: str, resort: int = 0, seed: int = 7):
    """A random bonded packing at Phi = 0.45 (bonds within 1.05 (r_i + r_j), weak enough to
    break), its bottom tenth driven along x at 1 mm/s and every particle pulled down by
    1e-9 N: bonds break, contacts open and close, the neighbour list rebuilds. Returns the
    Simulation (not yet run) and the generator that placed it (for further draws)."""
    from warpgel.engine import ContactModel, Simulation

    rng = np.random.default_rng(seed)
    L = R * (4 * np.pi * n / (3 * 0.45)) ** (1 / 3)
    s = wg.Structure(rng.uniform(0, L, (n, 3)), R, wg.Box.cube(L))
    model = ContactModel(
        kn=100.0, ks=10.0, friction=0.3, damping=0.7, bond_normal_strength=2e-6, bond_shear_strength=2e-6
    )
    sim = Simulation(s, model, device=device, resort=resort)
    sim.install_bonds(eps=0.05)
    sim.set_prescribed(sim.positions[:, 2] < 0.1 * L, velocity=(1e-3, 0.0, 0.0))
    sim.set_external_force((0.0, 0.0, -1e-9))
    return sim, rng
