"""Pore probes and the pore size distribution (thesis sec. 5.2.1, 5.3.1)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from warpgel import Box, Structure
from warpgel.analysis.pores import PoreSizes, surface_distances


def brute_force(structure, points):
    d = structure.box.minimum_image(points[:, None, :] - structure.positions[None, :, :])
    return (np.linalg.norm(d, axis=2) - structure.radii[None, :]).min(axis=1)


def face_points(rng, L, n):
    """Points crowded against the faces, edges and corners of the box, plus uniform ones."""
    p = rng.random((n, 3)) * L
    near = rng.random((n, 3)) < 0.5
    side = rng.random((n, 3)) < 0.5
    eps = rng.random((n, 3)) * 0.05 * L
    p = np.where(near, np.where(side, eps, L - eps), p)
    return np.minimum(p, np.nextafter(L, 0))


@pytest.mark.parametrize("periodic", [True, (True, False, True), False])
def test_distances_match_brute_force_across_faces(device, rng, periodic):
    L = np.array([9.0, 11.0, 10.0])
    box = Box(L, periodic)
    x = rng.random((250, 3)) * L
    s = Structure(x, rng.uniform(0.2, 0.6, 250), box)
    p = face_points(rng, L, 4000)
    np.testing.assert_allclose(surface_distances(s, p, device), brute_force(s, p), rtol=0, atol=1e-12)


def test_far_points_use_the_fallback_passes_and_stay_exact(device, rng):
    # All particles in one corner: most points lie many cutoffs away from any surface, so
    # the coarser-grid passes and the all-particle pass must supply the exact minimum.
    L = np.array([40.0, 40.0, 40.0])
    s = Structure(rng.random((300, 3)) * 6.0, 0.5, Box(L))
    p = rng.random((3000, 3)) * L
    np.testing.assert_allclose(surface_distances(s, p, device), brute_force(s, p), rtol=0, atol=1e-12)


def test_poisson_void_fraction_and_distance_law(device, rng):
    # Overlapping spheres of radius r at Poisson centres (a Boolean model): the uncovered
    # fraction is exp(-rho V_excl) with V_excl = 4/3 pi r^3 for point probes, and the
    # distance from an uncovered point to the nearest surface exceeds s with probability
    # exp(-rho 4/3 pi ((r + s)^3 - r^3)).
    n, r, L = 2000, 1.0, 20.0
    rho = n / L**3
    s = Structure(rng.random((n, 3)) * L, r, Box(L))
    ps = PoreSizes(n_points=100_000, seed=3, device=device).compute(s)
    expected = np.exp(-rho * 4.0 / 3.0 * np.pi * r**3)
    # Tolerances: Monte Carlo error (~0.0015) plus the spread between realisations of the
    # sphere centres (~0.005 for 2000 spheres, measured over seeds).
    assert abs(ps.void_fraction - expected) < 0.012
    d = ps.distances
    for t, tol in ((0.1, 0.02), (0.3, 0.02), (0.6, 0.01)):
        law = np.exp(-rho * 4.0 / 3.0 * np.pi * ((r + t) ** 3 - r**3))
        assert abs(np.mean(d > t * r) - law) < tol
    # P_greater is the empirical tail at the bin centres; I_ps (eq. 5.9) is its midpoint sum.
    np.testing.assert_allclose(ps.P_greater, [np.mean(d / r > x) for x in ps.r])
    assert ps.I_ps == pytest.approx(np.mean(d) / r, rel=1e-3)
    assert np.sum(ps.E_V) * ps.resolution == pytest.approx(1.0)
    assert ps.a > 0 and ps.r2 > 0.95


def test_erfc_fit_recovers_parameters(rng):
    # Eq. 5.6 evaluated on a grid is fitted back exactly (a: width, b: location, in r0).
    from warpgel.analysis.pores import _erfc_model

    r = np.linspace(0.01, 2.0, 100)
    ps = PoreSizes()
    ps._r, ps._P, ps._r0 = r, _erfc_model(r, 0.4, 0.05), 1.0
    ps._distances = np.abs(rng.normal(0.05, 0.4, 1000))
    ps._fit()
    assert ps._a == pytest.approx(0.4, rel=1e-6) and ps._b == pytest.approx(0.05, abs=1e-6)
    assert ps._r2 == pytest.approx(1.0)


def test_seeded_and_permutation_invariant(rng):
    n, L = 500, 10.0
    x = rng.random((n, 3)) * L
    s = Structure(x, 0.6, Box(L))
    a = PoreSizes(n_points=20_000, seed=7, device="cpu").compute(s)
    b = PoreSizes(n_points=20_000, seed=7, device="cpu").compute(s)
    perm = rng.permutation(n)
    c = PoreSizes(n_points=20_000, seed=7, device="cpu").compute(Structure(x[perm], 0.6, Box(L)))
    d = PoreSizes(n_points=20_000, seed=8, device="cpu").compute(s)
    np.testing.assert_array_equal(a.distances, b.distances)
    np.testing.assert_array_equal(a.distances, c.distances)
    assert a.report() == c.report()
    assert not np.array_equal(a.distances, d.distances)
    rep = a.report()
    assert set(rep) >= {"r", "E_V", "P_greater", "a", "b", "r2", "I_ps"}
    assert len(rep["r"]) == len(rep["E_V"]) == len(rep["P_greater"])


def test_errors():
    from warpgel.errors import InputError

    with pytest.raises(InputError):
        PoreSizes(n_points=0)
    with pytest.raises(InputError):
        _ = PoreSizes().r


@settings(max_examples=5, deadline=None, derandomize=True)
@given(
    shift=st.tuples(*[st.floats(-20.0, 20.0, allow_nan=False)] * 3),
    seed=st.integers(0, 2**32 - 1),
)
def test_property_shift_and_permutation(shift, seed):
    # A permutation of the particles leaves every distance unchanged (exactly); a periodic
    # shift moves the structure against the fixed test points, so the measures agree
    # within the Monte Carlo error only.
    rng = np.random.default_rng(seed)
    n, L = 400, 8.0
    x = rng.random((n, 3)) * L
    a = PoreSizes(n_points=40_000, seed=1, device="cpu").compute(Structure(x, 0.5, Box(L)))
    perm = rng.permutation(n)
    b = PoreSizes(n_points=40_000, seed=1, device="cpu").compute(Structure(x[perm], 0.5, Box(L)))
    np.testing.assert_array_equal(a.distances, b.distances)
    c = PoreSizes(n_points=40_000, seed=1, device="cpu").compute(
        Structure(x + np.asarray(shift), 0.5, Box(L))
    )
    assert abs(c.void_fraction - a.void_fraction) < 0.015  # ~4 sigma of two 4e4-point estimates
    assert c.I_ps == pytest.approx(a.I_ps, rel=0.04)  # ~4 sigma
