"""Storage locality over a Brownian run (benchmarks/locality.py, issue 16): particles that
diffuse a few diameters scatter the Morton numbering of their neighbours, the in-run re-sort
(Simulation(resort=k), ids kept as labels) restores it, and the two runs end bit-identical
in id order."""

import numpy as np
from scipy.spatial import cKDTree

from warpgel.ordering import morton_order

from .helpers import benchmark

N, PHI, STEPS, WINDOWS, TRAVEL = 1500, 0.3, 800, 4, 3.0


def _same_warp(pairs: np.ndarray, rank: np.ndarray) -> float:
    return float(np.mean(rank[pairs[:, 0]] // 32 == rank[pairs[:, 1]] // 32))


def test_locality_decays_without_resort_and_is_restored_by_it_with_the_same_result():
    bench = benchmark("locality")
    s = bench.suspension(N, PHI, seed=3)
    cfg = bench.settings(N, STEPS, TRAVEL, rebuild_steps=10)
    k = cfg["resort"]  # one re-sort per RMS diffusion of one diameter (one Morton cell)
    runs = {
        every: bench.run(s, cfg, steps=STEPS, windows=WINDOWS, resort=every, device="cpu", seed=1)
        for every in (0, k)
    }
    (plain, sim), (resorted, sim_r) = runs[0], runs[k]
    assert sim.state.perm is None and sim_r.state.perm is not None  # stored apart
    assert sum(r["resorts"] for r in resorted[1:]) >= 3

    # diffusion: free-draining spheres, excluded volume only hinders. MSD / 6 D t lies between
    # the long-time hard-sphere value without hydrodynamics, D_L / D = 1 - 2 Phi, and 1 (the
    # RMS over N particles is good to ~1 %)
    t = STEPS * cfg["dt"]
    ratio = plain[-1]["rms_d0"] * bench.D0 / np.sqrt(6 * cfg["diffusion"] * t)
    assert np.sqrt(1 - 2 * PHI) - 0.03 < ratio < 1.03
    assert plain[-1]["rms_d0"] > 2.0

    # without re-sort: a 32-particle block of the Morton numbering spans a cube of edge
    # (32 pi / (6 Phi))^(1/3) d0 = 3.8 d0; pairs whose relative displacement (sqrt 2 x 2.6 d0
    # RMS) is that large came from other blocks, so more than half of the locality above a
    # random numbering's (31 / (N - 1)) is gone
    rand = 31 / (N - 1)
    start, end = plain[0]["same_warp"], plain[-1]["same_warp"]
    assert end - rand < 0.5 * (start - rand)
    assert np.all(np.diff([r["same_warp"] for r in plain]) < 0)  # steadily
    # with it (every RMS diffusion of one diameter): within 20 % of a fresh Morton numbering
    for r in resorted[1:]:
        assert r["same_warp"] > 0.8 * r["same_warp_resorted"] and r["same_warp"] > 2 * end

    # the same run, to the bit, in id order
    np.testing.assert_array_equal(sim_r.positions, sim.positions)
    np.testing.assert_array_equal(sim_r.velocities, sim.velocities)

    # a re-sort now gives the locality of a Morton numbering of the current positions: the
    # candidate pairs (centre distance < d0 + skin) by a k-d tree, ranked by morton_order
    # of the positions in id order (the plain run is stored in id order, so ties in a cell
    # break the same way)
    sim.resort()
    sim.request_rebuild()
    sim.update_neighbors()
    x = sim.positions
    pairs = cKDTree(x, boxsize=s.box.L).query_pairs(bench.D0 + cfg["skin"], output_type="ndarray")
    rank = np.empty(N, dtype=np.int64)
    rank[morton_order(x, s.box, bench.D0)] = np.arange(N)
    got = bench.locality(sim)
    assert got["pairs_per_particle"] == len(pairs) / N
    assert got["same_warp"] == _same_warp(pairs, rank) > 2 * end
