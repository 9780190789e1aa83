"""Old engine against new engine in one call: the same packing, the same steps, side by side.

    python benchmarks/engine_compare.py --device cuda --baseline .devbase \\
        --sizes 8000 1000000 20000000 --json out/compare.json

`--baseline PATH [TAG=PATH ...]` names trees whose `warpgel` package (with `warpgel/kernels`)
is imported with PYTHONPATH=PATH (e.g. .devbase: main e9bd648 with kernels/ moved to
warpgel/kernels); the first is "old", others are tagged (`main=/tmp/main`). The new engine is
the `warpgel` this interpreter imports. Each engine runs in its own subprocess (fresh device
memory), on the same packing file, for the same steps, one after the other in this call.

Packings (--packing), built once by the new tree and cached (--cache):

- ``random`` (default): the benchmarks/dem_step.py packing: 8 000 spheres placed at random at
  Phi = 0.55, grown r/5 -> r with quick-min relaxations, pairs within 1.01 (r_i + r_j)
  bonded (~5 bonds and contacts per particle); friction 0.3, damping 0.7, bond strengths
  1e-4 / 1e-6 N. Larger N tile that periodic cube k^3 times (N = 8 000 k^3 >= the size asked
  for: 1e6 -> k = 5, 2e7 -> k = 14, 2.2e7), which keeps its local structure exactly.
- ``dense``: the issue's CPU reference: grown to Phi = 0.65, no bonds (z ~ 6.8 touching
  contacts), friction 0.3, shear history.

Ids (--order): ``random`` (a seeded permutation: the spatially random order a generator
leaves), ``morton`` (sorted along a Morton curve of 2r cells) or ``tile``.

Per engine: particle-steps/s (wall; on CPU also per CPU second of the single-threaded
backend, which is what a loaded machine can still measure), device bytes per particle of
every Warp array the Simulation holds, the CUDA mempool in use after set-up and its high
mark, rebuilds, a digest of the final positions (equal digests: bit-identical runs) and on
CUDA the kernel times of 20 uncaptured steps (wp.ScopedTimer, TIMING_KERNEL).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

R = 0.25e-6
BASE_N = 8000
DENSE_PHI = 0.65
HERE = Path(__file__).resolve()


# ---------------------------------------------------------------------- packings (new tree)
def _base(kind: str, device: str, cache: Path) -> Path:
    path = cache / f"base_{kind}_{BASE_N}.npz"
    if not path.exists():
        sys.path.insert(0, str(HERE.parent))
        import dem_step

        phi = 0.55 if kind == "random" else DENSE_PHI
        s, _ = dem_step.random_packing(BASE_N, device, phi=phi)
        cache.mkdir(parents=True, exist_ok=True)
        np.savez(path, x=s.positions, L=s.box.L)
    return path


def packing(kind: str, n: int, order: str, device: str, cache: Path) -> tuple[Path, int]:
    """The packing file of >= n particles (module docstring) and its particle count."""
    from warpgel.box import Box
    from warpgel.ordering import morton_order

    k = max(1, int(np.ceil((n / BASE_N) ** (1 / 3) - 1e-9)))
    path = cache / f"{kind}_{BASE_N * k**3}_{order}.npz"
    if not path.exists():
        base = np.load(_base(kind, device, cache))
        x0, L0 = base["x"], base["L"]
        shifts = np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3) * L0
        x = (x0[None, :, :] + shifts[:, None, :]).reshape(-1, 3)
        L = L0 * k
        if order == "random":
            x = x[np.random.default_rng(5).permutation(len(x))]
        elif order == "morton":
            x = x[morton_order(x, Box(L), 2 * R)]
        np.savez(path, x=x, L=L)
    return path, BASE_N * k**3


# ---------------------------------------------------------------------- worker (either tree)
def _device_bytes(sim) -> int:
    """Bytes of every Warp array reachable from the Simulation (its components, two levels)."""
    import warp as wp

    seen: dict[int, int] = {}

    def walk(obj, depth):
        for v in vars(obj).values():
            if isinstance(v, wp.array):
                seen[v.ptr or id(v)] = v.capacity
            elif depth and type(v).__module__.startswith("warpgel") and hasattr(v, "__dict__"):
                walk(v, depth - 1)

    walk(sim, 3)
    return sum(seen.values())


def _kernel_ms(sim, steps: int) -> dict:
    import warp as wp

    sim.use_graph = False
    with wp.ScopedTimer("profile", print=False, synchronize=True, cuda_filter=wp.TIMING_KERNEL) as t:
        sim.run(steps)
    out: dict[str, float] = {}
    for r in t.timing_results:
        out[r.name] = out.get(r.name, 0.0) + r.elapsed / steps
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def worker(a) -> dict:
    import warp as wp

    import warpgel as wg
    from warpgel.engine import ContactModel, Simulation

    wp.config.quiet = True
    wp.init()
    d = np.load(a.npz)
    s = wg.Structure(d["x"], R, wg.Box(d["L"]))
    bonded = a.packing != "dense"
    model = ContactModel(
        kn=100.0,
        ks=10.0,
        friction=0.3,
        damping=0.7,
        bond_normal_strength=1e-4,
        bond_shear_strength=1e-6,
    )
    cuda = wp.get_device(a.device).is_cuda
    t0 = time.perf_counter()
    sim = Simulation(s, model, device=a.device, capacity=16, contacts=12)
    if bonded:
        sim.install_bonds(0.01)
    sim.velocities = np.random.default_rng(1).normal(scale=1e-3, size=(sim.n, 3))
    sim.run(2 * a.chunk, chunk=a.chunk)  # compile, capture, warm up
    wp.synchronize_device(a.device)
    setup = time.perf_counter() - t0
    mem_now = wp.get_mempool_used_mem_current(a.device) if cuda else None
    best, cpu_best = 0.0, 0.0
    for _ in range(a.repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        sim.run(a.steps, chunk=a.chunk)
        wp.synchronize_device(a.device)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        best, cpu_best = max(best, sim.n * a.steps / wall), max(cpu_best, sim.n * a.steps / cpu)
    x = np.ascontiguousarray(sim.positions)
    out = {
        "warpgel": wg.__file__,
        "device": wp.get_device(a.device).name,
        "n": sim.n,
        "steps": a.steps * a.repeat,
        "setup_s": setup,
        "particle_steps_per_s": best,
        "particle_steps_per_cpu_s": None if cuda else cpu_best,
        "bytes_per_particle": _device_bytes(sim) / sim.n,
        "mempool_bytes_per_particle": None if mem_now is None else mem_now / sim.n,
        "mempool_high_bytes": wp.get_mempool_used_mem_high(a.device) if cuda else None,
        "rebuilds": sim.diagnostics.rebuilds,
        "positions_sha256": hashlib.sha256(x.tobytes()).hexdigest(),
    }
    if sim.n <= 2_000_000:
        out["bonds_per_particle"] = 2 * sim.n_bonds / sim.n
    if cuda and a.profile:
        out["kernel_ms_per_step"] = _kernel_ms(sim, 20)
    return out


# ---------------------------------------------------------------------- driver
def _run_worker(tree: str | None, npz: Path, args, n: int) -> dict:
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(Path(tree).resolve()), env.get("PYTHONPATH", "")]).rstrip(
            os.pathsep
        )
    if args.steps:
        steps = args.steps
    elif args.device.startswith("cuda"):
        steps = 2000 if n <= 1_000_000 else 200
    else:
        steps = 128
    cmd = [sys.executable, str(HERE), "--worker", "--npz", str(npz), "--device", args.device]
    cmd += [
        "--packing",
        args.packing,
        "--steps",
        str(steps),
        "--chunk",
        str(args.chunk),
        "--repeat",
        str(args.repeat),
    ]
    cmd += ["--no-profile"] if args.no_profile else []
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=args.timeout)
    if p.returncode != 0:
        return {"error": (p.stderr or p.stdout)[-2000:]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def _baselines(specs: list[str]) -> list[tuple[str, str]]:
    """[(tag, tree)] of --baseline: the first untagged one is "old", the rest "base2", ..."""
    out = []
    for k, spec in enumerate(specs):
        tag, _, tree = spec.rpartition("=") if "=" in spec else ("", "", spec)
        out.append((tag or ("old" if k == 0 else f"base{k + 1}"), tree))
    return out


def _line(tag: str, r: dict) -> str:
    if "error" in r:
        return f"  {tag:<4} FAILED: {r['error'].strip().splitlines()[-1]}"
    cpu = r.get("particle_steps_per_cpu_s")
    mem = r.get("mempool_bytes_per_particle")
    return (
        f"  {tag:<4} {r['particle_steps_per_s']:.3e} p-steps/s"
        + (f" ({cpu:.3e} per CPU s)" if cpu else "")
        + f"  {r['bytes_per_particle']:.0f} B/particle"
        + (f" (mempool {mem:.0f})" if mem else "")
        + f"  {r['rebuilds']} rebuilds  sha {r['positions_sha256'][:12]}  [{r['warpgel']}]"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cuda")
    ap.add_argument(
        "--baseline", nargs="+", default=[], help="trees of older engines (PYTHONPATH roots; TAG=PATH)"
    )
    ap.add_argument("--sizes", type=int, nargs="+", default=[8000, 1_000_000, 20_000_000])
    ap.add_argument("--packing", choices=("random", "dense"), default="random")
    ap.add_argument("--order", choices=("random", "morton", "tile"), default="random")
    ap.add_argument(
        "--steps", type=int, default=None, help="timed steps (default: 2000 CUDA, 200 at 2e7, 128 CPU)"
    )
    ap.add_argument("--repeat", type=int, default=1, help="timed runs (the best counts)")
    ap.add_argument("--chunk", type=int, default=64)
    ap.add_argument("--cache", default="out/engine_compare", help="packing files")
    ap.add_argument("--timeout", type=int, default=590)
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--json", default=None)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--npz", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        args.profile = not args.no_profile
        print(json.dumps(worker(args)))
        return
    import warpgel.device as wdev

    args.device = wdev.resolve(args.device)
    rows = []
    for size in args.sizes:
        npz, n = packing(args.packing, size, args.order, args.device, Path(args.cache))
        row = {"n": n, "packing": args.packing, "order": args.order}
        print(f"{args.packing} packing, ids {args.order}, N = {n} on {args.device}", flush=True)
        engines = _baselines(args.baseline) + [("new", None)]
        for tag, tree in engines:
            row[tag] = _run_worker(tree, npz, args, n)
            print(_line(tag, row[tag]), flush=True)
        for tag, _ in engines[:-1]:
            o, w = row[tag], row["new"]
            if "error" in o or "error" in w:
                continue
            key = "particle_steps_per_cpu_s" if o.get("particle_steps_per_cpu_s") else "particle_steps_per_s"
            same = o["positions_sha256"] == w["positions_sha256"]
            row.setdefault("speedups", {})[tag] = w[key] / o[key]
            row.setdefault("bit_identical_to", {})[tag] = same
            if tag == "old":
                row["speedup"], row["bit_identical"] = w[key] / o[key], same
            print(f"  new / {tag} = {w[key] / o[key]:.2f}x, bit-identical: {same}", flush=True)
        rows.append(row)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
