"""Voronoi volumes and the k-gamma free-volume distribution (thesis sec. 5.2.3, 5.3.3)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from warpgel import Box, Structure
from warpgel.analysis.voronoi import Voronoi, _kgamma, voronoi_volumes
from warpgel.errors import InputError


def lattice(m, basis, a=1.0, offset=0.25):
    g = np.stack(np.meshgrid(*[np.arange(m)] * 3, indexing="ij"), -1).reshape(-1, 3)
    return ((g[:, None, :] + np.asarray(basis)[None] + offset) * a).reshape(-1, 3)


SC = [[0, 0, 0]]
FCC = [[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]


def dense_packing(rng, n=1000, phi=0.62, steps=300):
    """Soft spheres pushed apart from random centres: a dense, disordered, periodic packing."""
    L = 1.0
    r = (phi * L**3 / n * 3 / (4 * np.pi)) ** (1 / 3)
    x = rng.random((n, 3)) * L
    for _ in range(steps):
        pairs = cKDTree(x, boxsize=L).query_pairs(2 * r, output_type="ndarray")
        if pairs.size == 0:
            break
        d = x[pairs[:, 1]] - x[pairs[:, 0]]
        d -= L * np.round(d / L)
        dist = np.linalg.norm(d, axis=1)
        push = (0.5 * (2 * r - dist) / dist)[:, None] * d
        dx = np.zeros_like(x)
        np.add.at(dx, pairs[:, 0], -push)
        np.add.at(dx, pairs[:, 1], push)
        x = np.mod(x + dx, L)
    return x, r, L


@pytest.mark.parametrize("basis,m", [(SC, 8), (FCC, 5)])
def test_lattice_cells_all_equal(basis, m):
    s = Structure(lattice(m, basis), 0.3, Box(float(m)))
    np.testing.assert_allclose(voronoi_volumes(s), s.box.volume / s.n, rtol=1e-10)


def test_closed_box_lattices():
    # Simple cubic half a spacing from the walls: the mirror images continue the lattice,
    # so every cell is the unit cube.
    s = Structure(lattice(6, SC, offset=0.5), 0.3, Box(6.0, False))
    np.testing.assert_allclose(voronoi_volumes(s), 1.0, rtol=1e-10)
    # fcc with sites on every wall (the walls are lattice mirror planes): a cell is the
    # rhombic dodecahedron of volume 1/4, halved for each wall its centre lies on.
    m = 4
    g = np.stack(np.meshgrid(*[np.arange(2 * m + 1) / 2] * 3, indexing="ij"), -1).reshape(-1, 3)
    g = g[np.round(2 * g.sum(axis=1)).astype(int) % 2 == 0]
    s = Structure(g, 0.3, Box(float(m), False))
    walls = np.sum((g == 0) | (g == m), axis=1)
    v = voronoi_volumes(s)
    np.testing.assert_allclose(v, 0.25 * 0.5**walls, rtol=1e-10)
    assert v.sum() == pytest.approx(m**3, rel=1e-12)


def _freud_volumes(x, L):
    freud = pytest.importorskip("freud")
    fv = freud.locality.Voronoi()
    fv.compute((freud.box.Box.cube(L), x - L / 2))
    return np.asarray(fv.volumes)


def _float32_exact(x, L):
    # freud stores positions as float32: give both codes the very same (float32) centres,
    # expressed in freud's centred box, so the comparison can be at 1e-8.
    xf = (x - L / 2).astype(np.float32).astype(np.float64)
    return np.minimum(xf + L / 2, np.nextafter(L, 0))


@pytest.mark.parametrize("kind", ["random", "dense", "jittered_fcc"])
def test_volumes_match_freud(rng, kind):
    if kind == "random":
        L = 10.0
        x = rng.random((1500, 3)) * L
    elif kind == "dense":
        x, _, L = dense_packing(rng)
    else:
        L = 5.0
        x = np.mod(lattice(5, FCC, offset=0.0) + rng.normal(0, 1e-3, (500, 3)), L)
    x = _float32_exact(x, L)
    v = voronoi_volumes(Structure(x, 1e-3 * L, Box(L)))
    ref = _freud_volumes(x, L)
    np.testing.assert_allclose(v, ref, rtol=1e-8)
    assert v.sum() == pytest.approx(L**3, rel=1e-10)


def test_poisson_voronoi_k(rng):
    # The Poisson-Voronoi volume distribution is close to a gamma law with k = 5.586
    # (variance of V / mean V = 0.179). With 8000 cells the sample variance is good to
    # about 2 % (one sigma), so k must fall within +-0.35 (~3 sigma).
    n, L = 8000, 20.0
    s = Structure(rng.random((n, 3)) * L, 1e-6, Box(L))
    vo = Voronoi(v_min_factor=0.0).compute(s)
    assert vo.k_empirical == pytest.approx(5.586, abs=0.35)
    assert vo.k_fit == pytest.approx(5.586, abs=0.5)
    assert vo.r2 > 0.98
    assert vo.volumes.sum() == pytest.approx(L**3, rel=1e-10)
    assert np.mean(vo.nu_values) == pytest.approx(1.0)


def test_free_volume_and_report(rng):
    x, r, L = dense_packing(rng, n=500, phi=0.5, steps=100)
    s = Structure(x, r, Box(L))
    vo = Voronoi().compute(s)
    v_min = 1.325 * 4 / 3 * np.pi * r**3
    np.testing.assert_allclose(vo.free_volumes, vo.volumes - v_min)
    mean_free = (1 / s.volume_fraction - 1.325) * 4 / 3 * np.pi * r**3  # thesis sec. 5.2.3
    assert np.mean(vo.free_volumes) == pytest.approx(mean_free)
    assert vo.k_empirical == pytest.approx(np.mean(vo.free_volumes) ** 2 / np.var(vo.free_volumes))
    assert np.sum(vo.p) * vo.bin_width == pytest.approx(1.0)
    rep = vo.report()
    assert set(rep) >= {"nu", "p", "k_fit", "k_empirical", "r2"}
    assert len(rep["nu"]) == len(rep["p"])


def test_kgamma_is_a_normalised_density_with_unit_mean():
    nu = np.linspace(0, 20, 200_001)
    for k in (2.8, 8.6, 62.3):
        f = _kgamma(nu, k)
        assert np.trapezoid(f, nu) == pytest.approx(1.0, abs=1e-6)
        assert np.trapezoid(nu * f, nu) == pytest.approx(1.0, abs=1e-6)


def test_invariant_under_shift_and_permutation(rng):
    n, L = 800, 8.0
    x = rng.random((n, 3)) * L
    v = voronoi_volumes(Structure(x, 0.1, Box(L)))
    perm = rng.permutation(n)
    np.testing.assert_allclose(voronoi_volumes(Structure(x[perm], 0.1, Box(L))), v[perm], rtol=1e-10)
    shifted = np.mod(x + np.array([3.3, -1.7, 7.9]), L)
    np.testing.assert_allclose(voronoi_volumes(Structure(shifted, 0.1, Box(L))), v, rtol=1e-9)


def test_closed_and_mixed_boxes_fill_the_box(rng):
    L = np.array([6.0, 7.0, 8.0])
    x = rng.random((600, 3)) * L
    for periodic in [(True, False, True), False]:
        v = voronoi_volumes(Structure(x, 0.1, Box(L, periodic)))
        assert v.sum() == pytest.approx(np.prod(L), rel=1e-10)
        assert np.all(v > 0)


def test_errors():
    with pytest.raises(InputError):
        voronoi_volumes(Structure([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [2.0, 2, 2]], 0.1, Box(4.0)))
    with pytest.raises(InputError):
        _ = Voronoi().k_fit


@settings(max_examples=8, deadline=None, derandomize=True)
@given(
    shift=st.tuples(*[st.floats(-20.0, 20.0, allow_nan=False)] * 3),
    seed=st.integers(0, 2**32 - 1),
)
def test_property_periodic_shift_and_permutation(shift, seed):
    rng = np.random.default_rng(seed)
    n, L = 300, 6.0
    x = rng.random((n, 3)) * L
    v = voronoi_volumes(Structure(x, 0.1, Box(L)))
    perm = rng.permutation(n)
    moved = Structure(x[perm] + np.asarray(shift), 0.1, Box(L))  # wrapped on construction
    np.testing.assert_allclose(voronoi_volumes(moved), v[perm], rtol=1e-9)
