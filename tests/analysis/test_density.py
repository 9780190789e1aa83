"""Density-fluctuation method (thesis sec. 5.2.2, eq. 5.3, 5.4, 5.10)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from warpgel import Box, Structure
from warpgel.analysis.density import DensityFluctuation, cell_counts, density_difference
from warpgel.errors import InputError


def lattice(m, basis, a=1.0, offset=0.25):
    g = np.stack(np.meshgrid(*[np.arange(m)] * 3, indexing="ij"), -1).reshape(-1, 3)
    return ((g[:, None, :] + np.asarray(basis)[None] + offset) * a).reshape(-1, 3)


SC = [[0, 0, 0]]
FCC = [[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]


@pytest.mark.parametrize("basis,m", [(SC, 12), (FCC, 6)])
def test_perfect_lattice_has_no_fluctuation_at_commensurate_nc(basis, m):
    # Offset by a quarter spacing (fcc: an eighth of the cell) so no site sits on a cell face.
    off = 0.25 if basis is SC else 0.125
    s = Structure(lattice(m, basis, offset=off), 0.3, Box(float(m)))
    df = DensityFluctuation(nc_max=13).compute(s)
    for nc, ratio in zip(df.n_c, df.sigma_over_E, strict=True):
        if m % nc == 0:
            assert ratio == 0.0, nc
        else:
            assert ratio > 0.0, nc
    assert df.I_df == pytest.approx(df.sigma_over_E.sum())


def test_counts_and_grid_spacing_by_hand():
    # Two particles in the lower corner cell, one in the upper one, n_c = 2 (8 cells).
    s = Structure([[0.1, 0.1, 0.1], [0.2, 0.4, 0.3], [1.9, 1.9, 1.9]], 0.05, Box(2.0))
    counts = cell_counts(s, 2)
    assert counts.sum() == 3 and counts[0] == 2 and counts[-1] == 1
    df = DensityFluctuation(nc_max=4).compute(s)
    E = 3 / 8
    assert df.E[0] == pytest.approx(E)
    assert df.sigma_over_E[0] == pytest.approx(np.std([2, 0, 0, 0, 0, 0, 0, 1]) / E)
    assert df.l_c.tolist() == pytest.approx([2.0 / n / 0.1 for n in (2, 3, 4)])


def test_poisson_fluctuation_is_multinomial(rng):
    # For N independent uniform centres the count per cell is binomial: sigma^2 = E (1 - 1/n_c^3).
    n = 20_000
    s = Structure(rng.random((n, 3)) * 10.0, 0.1, Box(10.0))
    df = DensityFluctuation(nc_max=20).compute(s)
    expected = np.sqrt(df.E * (1 - 1 / df.n_c**3)) / df.E
    sel = df.n_c >= 6  # enough cells for a sharp standard deviation
    np.testing.assert_allclose(df.sigma_over_E[sel], expected[sel], rtol=0.08)


def test_difference_eq_5_3_and_5_4(rng):
    n, L = 1728, 12.0
    lat = Structure(lattice(12, SC), 0.3, Box(L))
    poi = Structure(rng.random((n, 3)) * L, 0.3, Box(L))
    a = DensityFluctuation(nc_max=12).compute(poi)
    b = DensityFluctuation(nc_max=12).compute(lat)
    diff = a.difference(b)
    # Same N and box: eq. 5.3 reduces to eq. 5.4, (sigma_i - sigma_j) / E.
    np.testing.assert_allclose(diff["delta"], (a.sigma - b.sigma) / a.E)
    assert diff["l_c"] == pytest.approx((L / a.n_c / 0.6).tolist())
    assert density_difference(poi, lat, nc_max=12) == diff
    assert np.all(np.asarray(a.difference(a)["delta"]) == 0.0)


def test_permutation_invariance_and_report(rng):
    x = rng.random((500, 3)) * 5.0
    a = DensityFluctuation().compute(Structure(x, 0.2, Box(5.0)))
    b = DensityFluctuation().compute(Structure(x[rng.permutation(500)], 0.2, Box(5.0)))
    assert a.report() == b.report()
    rep = a.report()
    assert set(rep) >= {"n_c", "l_c", "sigma_over_E", "I_df"}
    assert rep["n_c"] == list(range(2, 34))


def test_errors():
    with pytest.raises(InputError):
        DensityFluctuation(nc_max=1)
    with pytest.raises(InputError):
        _ = DensityFluctuation().I_df


@settings(max_examples=10, deadline=None, derandomize=True)
@given(cells=st.tuples(*[st.integers(-5, 5)] * 3), seed=st.integers(0, 2**32 - 1))
def test_property_permutation_and_whole_cell_shift(cells, seed):
    # The grid is anchored at the box origin (as in the thesis), so sigma/E is invariant
    # under permutations and under periodic shifts by whole cells of that grid; other shifts
    # change it only statistically.
    rng = np.random.default_rng(seed)
    n, L, nc = 600, 6.0, 6
    x = rng.random((n, 3)) * L
    a = DensityFluctuation(nc_max=nc, nc_min=nc).compute(Structure(x, 0.2, Box(L)))
    moved = x[rng.permutation(n)] + np.asarray(cells) * (L / nc)
    b = DensityFluctuation(nc_max=nc, nc_min=nc).compute(Structure(moved, 0.2, Box(L)))
    assert b.sigma_over_E == pytest.approx(a.sigma_over_E, rel=1e-12)
