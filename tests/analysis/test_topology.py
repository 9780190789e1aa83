"""Topology methods on structures counted by hand: lattices, chains, small clusters."""

import math
import time

import numpy as np
import pytest

import warpgel
from warpgel.analysis.angles import BondAngles, DihedralAngles
from warpgel.analysis.clusters import Clusters
from warpgel.analysis.common_neighbors import CommonNeighbors
from warpgel.analysis.coordination import Coordination
from warpgel.analysis.neighbors import contacts, find_pairs
from warpgel.analysis.rdf import RDF
from warpgel.analysis.straight_paths import StraightPaths, at_least, exponential_fit, mean_length
from warpgel.errors import InputError

D = 0.5e-6  # particle diameter [m], as in the thesis


def lattice(kind: str, n: int, d: float = D):
    """Periodic cubic supercell of n^3 cells of a lattice with nearest-neighbour distance d."""
    if kind == "sc":
        a, base = d, np.zeros((1, 3))
    elif kind == "fcc":
        a, base = d * math.sqrt(2.0), np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    else:
        raise ValueError(kind)
    g = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = ((g[:, None, :] + base[None]) * a).reshape(-1, 3)
    return warpgel.Structure(x, d / 2, warpgel.Box(n * a))


def cluster_structure(x, d: float = D, pad: float = 3.0, periodic=False):
    x = np.asarray(x, dtype=float) * d
    x = x - x.min(axis=0) + pad * d
    L = x.max(axis=0) + pad * d
    return warpgel.Structure(x, d / 2, warpgel.Box(L, periodic))


def chain(n, direction=(1.0, 0.0, 0.0), d: float = D):
    u = np.asarray(direction, float) / np.linalg.norm(direction)
    return np.arange(n)[:, None] * u[None, :]


def tetrahedron():
    return np.array(
        [[0, 0, 0], [1, 0, 0], [0.5, math.sqrt(3) / 2, 0], [0.5, math.sqrt(3) / 6, math.sqrt(2 / 3)]]
    )


def bipyramid():
    """Two regular tetrahedra sharing the face (P, Q, R); apexes S, T are 1.633 d apart."""
    t = tetrahedron()
    c = t[:3].mean(axis=0)
    return np.vstack([t, 2 * c - t[3]])


def octahedron():
    s = 1 / math.sqrt(2)
    return np.array([[s, 0, 0], [-s, 0, 0], [0, s, 0], [0, -s, 0], [0, 0, s], [0, 0, -s]])


def angles_count(values, target, tol=0.05):
    return int(np.sum(np.abs(np.asarray(values) - target) < tol))


# -- pair search ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "periodic",
    [(True, True, True), (False, False, False), (True, False, True)],
    ids=["pbc", "closed", "mixed"],
)
def test_pair_search_matches_brute_force(device, periodic, rng):
    L = np.array([7.0, 5.5, 6.3]) * D
    x = rng.random((300, 3)) * L
    s = warpgel.Structure(x, D / 2, warpgel.Box(L, periodic))
    cut = 1.3 * D
    p = find_pairs(s, cutoff=cut, device=device)
    d = s.positions[None, :, :] - s.positions[:, None, :]
    d = s.box.minimum_image(d)
    r = np.linalg.norm(d, axis=-1)
    i, j = np.nonzero(np.triu(r <= cut, k=1))
    assert np.array_equal(p.i, i) and np.array_equal(p.j, j)
    np.testing.assert_allclose(p.vectors, d[i, j], atol=1e-18)


def test_contacts_polydisperse_and_tolerance():
    r = np.array([1.0, 2.0, 1.0]) * 1e-6
    x = np.array([[0, 0, 0], [3.01, 0, 0], [6.035, 0, 0]]) * 1e-6
    s = warpgel.Structure(x + 5e-6, r, warpgel.Box(20e-6, False))
    c = contacts(s, tolerance=0.01, device="cpu")
    assert list(zip(c.i, c.j, strict=True)) == [(0, 1), (1, 2)]  # 3.01, 3.025 <= 1.01 * 3
    c = contacts(s, tolerance=0.005, device="cpu")
    assert list(zip(c.i, c.j, strict=True)) == [(0, 1)]
    # A prescribed diameter overrides the radii (monodisperse analysis).
    c = contacts(s, tolerance=0.01, diameter=3.1e-6, device="cpu")
    assert len(c) == 2


# -- lattices -------------------------------------------------------------------------------
def test_fcc_by_hand():
    s = lattice("fcc", 3)
    N = s.n
    c = Coordination(device="cpu").compute(s)
    assert c.mean == 12 and c.std == 0 and c.histogram[12] == N and c.n_contacts == 6 * N
    cn = CommonNeighbors(device="cpu").compute(s)
    # Every fcc neighbour pair has 4 common neighbours (a ring: two bonded pairs).
    assert list(cn.CN) == [0, 0, 0, 0, 6 * N, 0]
    np.testing.assert_allclose(cn.CN_normalized, cn.CN / 12.0)
    b = BondAngles(device="cpu").compute(s)
    # Per particle, 66 triplets: 24 at 60, 12 at 90, 24 at 120, 6 at 180 degrees.
    assert b.n_triplets == 66 * N
    for angle, k in [(60, 24), (90, 12), (120, 24), (180, 6)]:
        assert angles_count(b.angles, angle) == k * N
    # Eq. A.3: sum p dtheta = 2 pi / 3 (p = 1 over [pi/3, pi]).
    assert np.sum(b.p) * math.pi / b.nbins == pytest.approx(2 * math.pi / 3)
    dh = DihedralAngles(device="cpu").compute(s)
    # Ring of 4 common neighbours: angles 70.5, 109.5, 70.5, 109.5 around the pair axis;
    # pairs of them: 2 x 70.5 (touching), 2 x 109.5 (sqrt 2 d apart), 2 x 180 (opposite).
    xi_t, xi_s = math.degrees(2 * math.asin(1 / math.sqrt(3))), math.degrees(2 * math.asin(math.sqrt(2 / 3)))
    assert xi_t == pytest.approx(70.53, abs=0.01) and xi_s == pytest.approx(109.47, abs=0.01)
    assert dh.n_tetrahedra == 6 * 6 * N
    for angle in (xi_t, xi_s, 180.0):
        assert angles_count(dh.angles, angle) == 12 * N
    assert dh.p[70] == 12 * N and dh.p[109] == 12 * N and dh.p[179] == 12 * N
    # Straight paths (theta_c = 30): only the 6 <110> lines per particle; each wraps the
    # box after 2n = 6 particles, so SP_l = 6 N for 3 <= l <= 6 and 0 beyond (no revisits).
    sp = StraightPaths(theta_c=30, l_max=9, device="cpu").compute(s)
    assert list(sp.counts) == [6 * N] * 4 + [0] * 3
    cl = Clusters(device="cpu").compute(s)
    assert list(cl.sizes) == [N] and list(cl.percolating) == [True, True, True]


def test_simple_cubic_by_hand():
    n = 4
    s = lattice("sc", n)
    N = s.n
    c = Coordination(device="cpu").compute(s)
    assert c.mean == 6 and list(c.histogram) == [0] * 6 + [N]
    cn = CommonNeighbors(device="cpu").compute(s)
    assert cn.CN[0] == 3 * N and cn.CN[1:].sum() == 0
    assert DihedralAngles(device="cpu").compute(s).n_tetrahedra == 0
    b = BondAngles(device="cpu").compute(s)
    assert angles_count(b.angles, 90) == 12 * N and angles_count(b.angles, 180) == 3 * N
    # Lines along x, y, z are rings of n particles across the periodic faces.
    sp = StraightPaths(theta_c=30, l_max=7, device="cpu").compute(s)
    assert list(sp.counts) == [3 * N, 3 * N, 0, 0, 0]
    assert sp.exact and sp.enumerated
    # With a cone wider than 90 degrees the bends count as well.
    assert StraightPaths(theta_c=91, l_max=3, device="cpu").compute(s).count(3) == 15 * N


def test_simple_cubic_rdf_shells():
    s = lattice("sc", 6)
    d0 = 0.97 * D  # keeps the lattice distances off the bin edges
    g = RDF(r_max=2.6, bins_per_diameter=20, diameter=d0, device="cpu").compute(s)
    # Neighbours in shells at 1, sqrt 2, sqrt 3, 2, sqrt 5, sqrt 6: 6, 12, 8, 6, 24, 24 per particle.
    assert g.counts.sum() * 2 / s.n == 6 + 12 + 8 + 6 + 24 + 24
    for r, k in [(1.0, 6), (math.sqrt(2), 12), (math.sqrt(3), 8), (2.0, 6), (math.sqrt(5), 24)]:
        b = int(r * D / d0 * 20)
        assert g.counts[b] * 2 / s.n == k
        assert g.r[b] == pytest.approx(r * D / d0, abs=0.05)
    # Integral of 4 pi rho r^2 g dr over the first shell gives 6 neighbours.
    rho = s.n / s.box.volume * d0**3
    edges = g.r_edges
    shell = 4 / 3 * math.pi * (edges[1:] ** 3 - edges[:-1] ** 3)
    assert g.g[20] * rho * shell[20] == pytest.approx(6.0)


# -- small clusters (dihedral peaks) ----------------------------------------------------------
def test_tetrahedron_dihedral_70_5():
    s = cluster_structure(tetrahedron())
    cn = CommonNeighbors(device="cpu").compute(s)
    assert list(cn.CN) == [0, 0, 6, 0, 0, 0]
    dh = DihedralAngles(device="cpu").compute(s)
    assert dh.n_tetrahedra == 6 and angles_count(dh.angles, 70.53) == 6


def test_octahedron_dihedral_109_5():
    s = cluster_structure(octahedron())
    assert list(CommonNeighbors(device="cpu").compute(s).CN) == [0, 0, 12, 0, 0, 0]
    dh = DihedralAngles(device="cpu").compute(s)
    assert dh.n_tetrahedra == 12 and angles_count(dh.angles, 109.47) == 12


def test_bipyramid_dihedral_141():
    """Two tetrahedra sharing a face (thesis: 141 deg = two juxtaposed tetrahedra)."""
    s = cluster_structure(bipyramid())
    cn = CommonNeighbors(device="cpu").compute(s)
    # 3 face edges with 3 common neighbours, 6 apex edges with 2.
    assert list(cn.CN) == [0, 0, 6, 3, 0, 0]
    dh = DihedralAngles(device="cpu").compute(s)
    assert dh.n_tetrahedra == 6 + 3 * 3
    assert angles_count(dh.angles, 70.53) == 12 and angles_count(dh.angles, 141.06) == 3
    assert dh.p[141] == 3


# -- chains ---------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [3, 7, 12])
def test_straight_chain_counts(n):
    s = cluster_structure(chain(n))
    sp = StraightPaths(l_max=15, device="cpu").compute(s)
    assert list(sp.counts) == [max(n - l + 1, 0) for l in range(3, 16)]
    assert sp.exact and sp.paths[3].shape == (n - 2, 3)
    assert np.all(sp.paths[n][0] == np.arange(n))
    assert list(sp.particles) == list(range(n))
    c = Coordination(device="cpu").compute(s)
    assert list(c.histogram) == [0, 2, n - 2]


def test_chain_across_periodic_face_and_ring():
    n = 8
    x = (chain(n) + np.array([-3.5, 0, 0])) * D  # crosses x = 0
    L = np.array([12.0, 4.0, 4.0]) * D
    s = warpgel.Structure(x + np.array([0, 2, 2]) * D, D / 2, warpgel.Box(L))
    sp = StraightPaths(l_max=10, device="cpu").compute(s)
    assert list(sp.counts) == [n - l + 1 for l in range(3, n + 1)] + [0, 0]
    cl = Clusters(device="cpu").compute(s)
    assert list(cl.sizes) == [n] and not cl.percolating.any()
    # Closing the chain over the periodic face: a ring of n, n paths of every length <= n.
    s = warpgel.Structure(x + np.array([0, 2, 2]) * D, D / 2, warpgel.Box([n * D, 4 * D, 4 * D]))
    sp = StraightPaths(l_max=10, device="cpu").compute(s)
    assert list(sp.counts) == [n] * (n - 2) + [0, 0]
    assert list(Clusters(device="cpu").compute(s).percolating) == [True, False, False]


def test_bent_chain():
    # Two arms of 5 particles sharing the corner particle 4, at 90 degrees.
    arm1 = chain(5)
    arm2 = arm1[4] + chain(5, (0, 1, 0))[1:]
    s = cluster_structure(np.vstack([arm1, arm2]))
    sp = StraightPaths(theta_c=30, l_max=9, device="cpu").compute(s)
    assert list(sp.counts) == [2 * (5 - l + 1) for l in range(3, 6)] + [0] * 4
    # A gentle 20 degree bend stays within the 30 degree cone but not within 15 degrees.
    a = math.radians(20)
    arm2 = arm1[4] + chain(5, (math.cos(a), math.sin(a), 0))[1:]
    s = cluster_structure(np.vstack([arm1, arm2]))
    assert list(StraightPaths(theta_c=30, l_max=9, device="cpu").compute(s).counts) == [
        9 - l + 1 for l in range(3, 10)
    ]
    assert (
        list(StraightPaths(theta_c=15, l_max=9, device="cpu").compute(s).counts)
        == [2 * (5 - l + 1) for l in range(3, 6)] + [0] * 4
    )


def test_planar_straight_loop_is_not_revisited():
    """A regular 13-gon (turning 27.7 deg < 30) can be walked round forever; paths stop at 13."""
    m = 13
    phi = 2 * math.pi / m
    R = 0.5 / math.sin(phi / 2)
    x = np.stack([R * np.cos(phi * np.arange(m)), R * np.sin(phi * np.arange(m)), np.zeros(m)], 1)
    s = cluster_structure(x)
    sp = StraightPaths(theta_c=30, l_max=16, device="cpu").compute(s)
    assert list(sp.counts) == [m] * (m - 2) + [0] * 3
    # The transfer matrix alone overcounts past the loop; it is flagged as inexact.
    with pytest.warns(UserWarning, match="upper bounds"):
        dp = StraightPaths(theta_c=30, l_max=16, max_elements=0, device="cpu").compute(s)
    assert not dp.exact and not dp.enumerated
    assert list(dp.counts[: m - 2]) == [m] * (m - 2) and dp.count(14) == m


def test_transfer_matrix_agrees_with_enumeration(rng):
    s = jittered_fcc(rng, n_cells=5, keep=0.6)
    a = StraightPaths(theta_c=30, l_max=8, device="cpu").compute(s)
    b = StraightPaths(theta_c=30, l_max=8, max_elements=0, device="cpu").compute(s)
    assert a.enumerated and not b.enumerated and b.exact
    assert a.counts.sum() > 0 and np.array_equal(a.counts, b.counts)
    with pytest.raises(InputError):
        _ = b.paths


def test_table_4_2_arithmetic():
    """lambda = 1.55 gives SP_mean = 3.27 and SP>=5 / SP>=4 = exp(-1.55) = 0.21 (Table 4.2)."""
    lengths = np.arange(3, 60)
    counts = 1e6 * np.exp(-1.55 * lengths)
    lam, _, r2 = exponential_fit(lengths, counts)
    assert lam == pytest.approx(1.55) and r2 == pytest.approx(1.0)
    assert mean_length(lengths, counts) == pytest.approx(3.27, abs=0.005)
    assert at_least(lengths, np.round(counts * 1e6), 5) / at_least(
        lengths, np.round(counts * 1e6), 4
    ) == pytest.approx(0.21, abs=0.005)
    # The thesis' homogeneous structure: SP>=5 / SP>=4 = 163 / 779 = 0.209, consistent.
    assert 163 / 779 == pytest.approx(math.exp(-1.55), abs=0.005)


def test_straight_path_report_keys():
    s = cluster_structure(chain(6))
    rep = StraightPaths(l_max=8, device="cpu").compute(s).report()
    assert rep["counts"] == {"3": 4, "4": 3, "5": 2, "6": 1, "7": 0, "8": 0}
    assert rep["at_least"] == {"4": 6, "5": 3}
    assert rep["mean_length"] == pytest.approx((3 * 4 + 4 * 3 + 5 * 2 + 6) / 10)
    assert rep["theta_c"] == 30 and rep["l_max"] == 8 and rep["lambda"] > 0 and 0 < rep["r2"] <= 1


# -- clusters -------------------------------------------------------------------------------
def test_clusters_sizes_and_percolation():
    L = 10.0
    a = chain(4) + [1, 1, 1]
    b = chain(3, (0, 1, 0)) + [6, 5, 5]
    c = np.array([[8.5, 8.5, 1.0]])
    x = np.vstack([a, b, c]) * D
    s = warpgel.Structure(x, D / 2, warpgel.Box(L * D))
    cl = Clusters(device="cpu").compute(s)
    assert list(cl.sizes) == [4, 3, 1] and cl.n_clusters == 3
    assert list(cl.labels) == [0] * 4 + [1] * 3 + [2]
    assert not cl.percolating.any()
    # A diagonal ring that wraps x and y at once percolates along both.
    n = 6
    u = np.array([1, 1, 0]) / math.sqrt(2)
    x = np.arange(n)[:, None] * u * D
    s = warpgel.Structure(x, D / 2, warpgel.Box([n * D / math.sqrt(2)] * 2 + [5 * D]))
    cl = Clusters(device="cpu").compute(s)
    assert list(cl.sizes) == [n] and list(cl.percolating) == [True, True, False]
    # Closed box: a cluster percolates when it touches both faces.
    s = warpgel.Structure(
        chain(5) * D + [D / 2, 2 * D, 2 * D], D / 2, warpgel.Box([5 * D, 4 * D, 4 * D], False)
    )
    assert list(Clusters(device="cpu").compute(s).percolating) == [True, False, False]


# -- misc -------------------------------------------------------------------------------------
def test_errors():
    s = lattice("sc", 4)
    with pytest.raises(InputError):
        _ = Coordination().mean
    with pytest.raises(InputError):
        StraightPaths(theta_c=0)
    with pytest.raises(InputError):
        StraightPaths(l_max=2)
    with pytest.raises(InputError):
        Coordination(tolerance=-0.1)
    c = contacts(s, tolerance=0.05, device="cpu")
    with pytest.raises(InputError, match="contact list"):
        Coordination(tolerance=0.01, device="cpu").compute(s, contacts=c)
    assert Coordination(tolerance=0.05, device="cpu").compute(s, contacts=c).mean == 6


def jittered_fcc(rng, n_cells=15, keep=0.6, jitter=0.002):
    s = lattice("fcc", n_cells)
    idx = np.sort(rng.choice(s.n, int(keep * s.n), replace=False))
    x = s.positions[idx] + rng.normal(0, jitter * D, (idx.size, 3))
    return warpgel.Structure(x, D / 2, s.box)


def test_suite_speed_8000_particles(rng):
    """Every topology method on 8000 particles (z ~ 7) in a fraction of the 10 s suite budget,
    the whole suite within it (CPU)."""
    from warpgel.analysis.report import analyze

    s = jittered_fcc(rng, n_cells=15, keep=8000 / 13500)
    assert s.n == 8000
    methods = "coordination,rdf,bond_angles,common_neighbors,dihedral_angles,straight_paths,clusters"
    analyze(s.select(np.arange(500)), methods)  # compile / warm up
    t = time.perf_counter()
    rep = analyze(s, methods)
    elapsed = time.perf_counter() - t
    assert rep["coordination"]["mean"] > 5
    assert rep["straight_paths"]["counts"]["5"] > 0
    assert elapsed < 5.0, rep["meta"]["timings_s"]
    # The whole suite, part B's methods with their defaults (1e6 pore probes) included.
    t = time.perf_counter()
    rep = analyze(s, "all")
    elapsed = time.perf_counter() - t
    assert {"pore_sizes", "density_fluctuation", "voronoi"} <= set(rep)
    assert elapsed < 10.0, rep["meta"]["timings_s"]
