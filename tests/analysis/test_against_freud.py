"""Cross-checks against freud 3.4: g(r) and cluster sizes on random and jammed-ish packings."""

import numpy as np
import pytest

import warpgel
from warpgel.analysis.clusters import Clusters
from warpgel.analysis.coordination import Coordination
from warpgel.analysis.rdf import RDF

freud = pytest.importorskip("freud")

D = 1.0


def poisson(rng, n=1500, L=12.0):
    return warpgel.Structure(rng.random((n, 3)) * L, D / 2, warpgel.Box(L))


def jammed(rng, n=600, phi=0.62, steps=400):
    """Soft-sphere packing: random points relaxed by pushing overlapping pairs apart."""
    from scipy.spatial import cKDTree

    L = (n * np.pi / 6 / phi) ** (1 / 3) * D
    x = rng.random((n, 3)) * L
    for _ in range(steps):
        pairs = cKDTree(x, boxsize=L).query_pairs(D, output_type="ndarray")
        if pairs.size == 0:
            break
        d = x[pairs[:, 1]] - x[pairs[:, 0]]
        d -= L * np.round(d / L)
        r = np.linalg.norm(d, axis=1)
        push = (0.5 * (D - r) / np.maximum(r, 1e-12))[:, None] * d
        dx = np.zeros_like(x)
        np.add.at(dx, pairs[:, 1], push)
        np.add.at(dx, pairs[:, 0], -push)
        x = np.mod(x + 0.8 * dx, L)
    return warpgel.Structure(x, D / 2, warpgel.Box(L))


def freud_system(s):
    L = s.box.L
    return freud.box.Box(*L), s.positions - L / 2


@pytest.mark.parametrize("make", [poisson, jammed], ids=["poisson", "jammed"])
def test_rdf_matches_freud(rng, make):
    s = make(rng)
    ours = RDF(r_max=3.5, bins_per_diameter=20, device="cpu").compute(s)
    f = freud.density.RDF(bins=70, r_max=3.5 * D)
    f.compute(system=freud_system(s))
    np.testing.assert_allclose(ours.r, f.bin_centers, atol=1e-6)
    # freud works in float32: a pair on a bin edge may land in the neighbouring bin.
    diff = 2 * ours.counts - np.asarray(f.bin_counts)
    assert abs(diff.sum()) <= 4 and np.abs(diff).max() <= 6
    expected = np.asarray(f.rdf) * (2 * ours.counts + 1e-300) / np.maximum(np.asarray(f.bin_counts), 1e-300)
    np.testing.assert_allclose(ours.g[f.bin_counts > 0], expected[f.bin_counts > 0], rtol=1e-5)
    np.testing.assert_allclose(ours.g, f.rdf, atol=0.02)
    if make is jammed:
        # A dense packing: strong contact peak near r = d0.
        assert ours.g[:25].max() > 3 and ours.r[np.argmax(ours.g)] == pytest.approx(1.0, abs=0.1)


@pytest.mark.parametrize("make, tol", [(poisson, 0.01), (jammed, 0.01), (jammed, 0.002)])
def test_cluster_sizes_match_freud(rng, make, tol):
    s = make(rng)
    cl = Clusters(tolerance=tol, device="cpu").compute(s)
    f = freud.cluster.Cluster()
    f.compute(freud_system(s), neighbors={"r_max": (1 + tol) * D})
    sizes = np.sort(np.bincount(f.cluster_idx))[::-1]
    np.testing.assert_array_equal(cl.sizes, sizes)
    assert cl.n_clusters == f.num_clusters
    # Same partition, not only the same sizes.
    ours = cl.labels
    theirs = np.asarray(f.cluster_idx)
    mapping = {}
    for a, b in zip(ours, theirs, strict=True):
        assert mapping.setdefault(a, b) == b


def test_coordination_matches_freud_neighbor_counts(rng):
    s = jammed(rng)
    ours = Coordination(tolerance=0.01, device="cpu").compute(s).z
    box, x = freud_system(s)
    nl = freud.locality.AABBQuery(box, x).query(x, {"r_max": 1.01 * D, "exclude_ii": True}).toNeighborList()
    np.testing.assert_array_equal(ours, np.asarray(nl.neighbor_counts))
