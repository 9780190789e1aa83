"""Every measure is invariant under a periodic shift of all positions and a permutation of
the particle order (hypothesis; small systems, few examples)."""

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import warpgel
from warpgel.analysis.angles import BondAngles, DihedralAngles
from warpgel.analysis.clusters import Clusters
from warpgel.analysis.common_neighbors import CommonNeighbors
from warpgel.analysis.coordination import Coordination
from warpgel.analysis.rdf import RDF
from warpgel.analysis.straight_paths import StraightPaths

D = 1.0
SETTINGS = settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def gel(seed: int, n_cells: int = 3, keep: float = 0.75):
    """Jittered fcc with vacancies in a periodic box: contacts, paths, clusters."""
    rng = np.random.default_rng(seed)
    a = D * math.sqrt(2.0)
    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    g = np.stack(np.meshgrid(*[np.arange(n_cells)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = ((g[:, None, :] + base[None]) * a).reshape(-1, 3)
    x = x[rng.random(len(x)) < keep]
    x = x + rng.normal(0, 2e-3 * D, x.shape)
    return warpgel.Structure(x, D / 2, warpgel.Box(n_cells * a))


def transformed(s, shift, perm):
    return warpgel.Structure(s.positions[perm] + np.asarray(shift) * s.box.L, s.radii[perm], s.box)


seeds = st.integers(0, 2**31 - 1)
shifts = st.tuples(*[st.floats(-1.0, 1.0, allow_nan=False)] * 3)


def same(a, b, rel=1e-12):
    """Nested report equality, floats to a relative tolerance."""
    if isinstance(a, dict):
        assert set(a) == set(b)
        for k in a:
            same(a[k], b[k], rel)
    elif isinstance(a, list):
        assert len(a) == len(b)
        for u, v in zip(a, b, strict=True):
            same(u, v, rel)
    elif isinstance(a, float):
        assert b == pytest.approx(a, rel=rel, abs=1e-300)
    else:
        assert a == b


def canonical_paths(paths: dict, ids: np.ndarray) -> dict:
    """l -> set of chains in original particle ids, direction-free."""
    out = {}
    for l, p in paths.items():
        q = ids[p]
        out[l] = {tuple(min(tuple(r), tuple(r[::-1]))) for r in q}
    return out


@SETTINGS
@given(seed=seeds, shift=shifts, pseed=seeds)
def test_topology_invariant(seed, shift, pseed):
    s = gel(seed)
    perm = np.random.default_rng(pseed).permutation(s.n)
    t = transformed(s, shift, perm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rdf cutoff capped at half the small box
        for cls in (Coordination, CommonNeighbors, BondAngles, DihedralAngles, Clusters):
            same(cls(device="cpu").compute(s).report(), cls(device="cpu").compute(t).report())
        a = RDF(r_max=2.0, device="cpu").compute(s)
        b = RDF(r_max=2.0, device="cpu").compute(t)
        np.testing.assert_array_equal(a.counts, b.counts)
        np.testing.assert_allclose(a.g, b.g, rtol=1e-12)
    # Per-particle results follow the permutation.
    np.testing.assert_array_equal(
        Coordination(device="cpu").compute(s).z[perm], Coordination(device="cpu").compute(t).z
    )
    sa = StraightPaths(l_max=10, device="cpu").compute(s)
    sb = StraightPaths(l_max=10, device="cpu").compute(t)
    same(sa.report(), sb.report())
    assert canonical_paths(sa.paths, np.arange(s.n)) == canonical_paths(sb.paths, perm)
    ca, cb = Clusters(device="cpu").compute(s), Clusters(device="cpu").compute(t)
    # Same partition: particles share a label in one iff they share it in the other.
    la, lb = ca.labels[perm], cb.labels
    assert np.array_equal(la[:, None] == la[None, :], lb[:, None] == lb[None, :])


@SETTINGS
@given(seed=seeds, shift=shifts, pseed=seeds)
def test_voronoi_invariant(seed, shift, pseed):
    vor = pytest.importorskip("warpgel.analysis.voronoi")
    s = gel(seed)
    perm = np.random.default_rng(pseed).permutation(s.n)
    t = transformed(s, shift, perm)
    a, b = vor.Voronoi().compute(s), vor.Voronoi().compute(t)
    np.testing.assert_allclose(a.volumes[perm], b.volumes, rtol=1e-8)
    ra, rb = a.report(), b.report()
    assert ra["k_empirical"] == pytest.approx(rb["k_empirical"], rel=1e-6)
    np.testing.assert_allclose(ra["p"], rb["p"], atol=1e-9)


@SETTINGS
@given(seed=seeds, pseed=seeds, cell=st.tuples(*[st.integers(-3, 3)] * 3), nc=st.integers(2, 5))
def test_density_fluctuation_invariant(seed, pseed, cell, nc):
    """Counts per cell of a box-fixed grid: invariant under permutations and under shifts by
    whole cells (which permute the cells periodically)."""
    den = pytest.importorskip("warpgel.analysis.density")
    s = gel(seed)
    perm = np.random.default_rng(pseed).permutation(s.n)
    # Jitter keeps centres off the cell faces, so whole-cell shifts cannot move a centre across one.
    t = transformed(s, np.asarray(cell) / nc, perm)
    a = den.DensityFluctuation(nc_max=nc, nc_min=nc).compute(s).report()
    b = den.DensityFluctuation(nc_max=nc, nc_min=nc).compute(t).report()
    assert a["n_c"] == b["n_c"]
    np.testing.assert_allclose(a["sigma_over_E"], b["sigma_over_E"], rtol=1e-12)


@SETTINGS
@given(seed=seeds, shift=shifts, pseed=seeds)
def test_pore_sizes_invariant(seed, shift, pseed):
    """Permutation: identical (same test points). Shift: the same structure probed at other
    points, so equal within the Monte Carlo error."""
    pores = pytest.importorskip("warpgel.analysis.pores")
    s = gel(seed)
    perm = np.random.default_rng(pseed).permutation(s.n)
    n_points = 20000
    a = pores.PoreSizes(n_points=n_points, seed=7, device="cpu").compute(s).report()
    b = (
        pores.PoreSizes(n_points=n_points, seed=7, device="cpu")
        .compute(transformed(s, (0, 0, 0), perm))
        .report()
    )
    assert a["E_V"] == b["E_V"] and a["I_ps"] == b["I_ps"]
    c = pores.PoreSizes(n_points=n_points, seed=7, device="cpu").compute(transformed(s, shift, perm)).report()
    p = a["void_fraction"]
    assert abs(c["void_fraction"] - p) < 5 * math.sqrt(p * (1 - p) / n_points) + 1e-12


@SETTINGS
@given(seed=seeds, shift=shifts, pseed=seeds)
def test_tracking_invariant(seed, shift, pseed):
    trk = pytest.importorskip("warpgel.analysis.tracking")
    rng = np.random.default_rng(seed)
    L = 10.0
    box = warpgel.Box(L)
    x0 = rng.random((40, 3)) * L
    frames = [box.wrap(x0 + k * rng.normal(0, 0.02, x0.shape)) for k in range(3)]
    perms = [np.random.default_rng(pseed + k).permutation(40) for k in range(3)]
    moved = [box.wrap(f[p] + np.asarray(shift) * L) for f, p in zip(frames, perms, strict=True)]
    a = trk.ParticleTracker(0.3, box=box).compute(frames)
    b = trk.ParticleTracker(0.3, box=box).compute(moved)
    assert a.n_trajectories == b.n_trajectories
    # Trajectory membership: frame-k particle i of the original is frame-k particle
    # inv(perm_k)[i] of the moved input; linked pairs must agree.
    la, lb = a.labels, b.labels
    for k in range(2):
        inv0, inv1 = np.argsort(perms[k]), np.argsort(perms[k + 1])
        link_a = la[k][:, None] == la[k + 1][None, :]
        link_b = lb[k][inv0][:, None] == lb[k + 1][inv1][None, :]
        assert np.array_equal(link_a, link_b)
