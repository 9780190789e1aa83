"""The relaxation reduction (Simulation.observe: kernels/relax.py relax_partials + relax_fold
levels): its fixed summation order, reproduced on the host to the bit, and its values against
host sums of the same quantities."""

import numpy as np
import pytest

from warpgel.engine import ContactModel, Simulation
from warpgel.engine.observables import fold, fold_levels, probe_rows

from .helpers import random_packing


def _host_fold(rows: np.ndarray, fan_in: int, max_col: int) -> np.ndarray:
    """Left-to-right folds of fan_in rows, level after level (float64, as relax_fold)."""
    while len(rows) > 1:
        out = []
        for first in range(0, len(rows), fan_in):
            s = rows[first].copy()
            for r in rows[first + 1 : first + fan_in]:
                for c in range(len(s)):
                    s[c] = max(s[c], r[c]) if c == max_col else s[c] + r[c]
            out.append(s)
        rows = np.array(out)
    return rows[0]


@pytest.mark.parametrize("p", [1, 31, 32, 33, 1025])
def test_the_fold_is_a_fixed_left_to_right_order(p):
    from warpgel.kernels import relax as kr

    rng = np.random.default_rng(p)
    # terms of very different sizes, so that another association would round differently
    rows = rng.standard_normal((p, kr.NCOL)) * 10.0 ** rng.integers(-8, 8, (p, kr.NCOL))
    levels = fold_levels(p, "cpu")
    levels[0].assign(rows)
    fold(levels)
    got = levels[-1].numpy().reshape(kr.NCOL)
    want = _host_fold(rows, kr.FAN_IN, int(kr.OVERLAP_MAX))
    assert np.array_equal(got, want)
    if p >= 33:  # the fold is not the plain sequential sum (the order is the fold's own)
        seq = np.array([sum(rows[:, c].tolist(), 0.0) for c in range(kr.NCOL)])
        assert np.allclose(got[: int(kr.OVERLAP_MAX)], seq[: int(kr.OVERLAP_MAX)], rtol=1e-9, atol=0)


def test_rows_per_particle_count():
    assert [probe_rows(n) for n in (0, 1, 8000, 8192, 9000, 131072, 1_000_000)] == [
        1, 1, 8000, 8192, 8192, 8192, 62500,
    ]  # fmt: skip


def test_observe_matches_host_sums_with_several_particles_per_row():
    """N = 9000 > 8192 rows: the partials pass visits two particles in some rows."""
    from warpgel.kernels import relax as kr

    n = 9000
    sim = Simulation(random_packing(n=n, phi=0.45, seed=2), ContactModel(kn=100.0), device="cpu")
    rng = np.random.default_rng(0)
    sim.velocities = rng.standard_normal((n, 3)) * 1e-3
    sim.run(3)
    a = sim.observe()
    assert sim._probe.n_partials == 8192 and len(sim._probe.levels) == 4  # 8192 -> 256 -> 8 -> 1
    assert a[kr.N_SELECTED] == n
    ke_t, ke_r = sim.kinetic_energy()
    assert a[kr.KINETIC] == pytest.approx(ke_t + ke_r, rel=1e-12)
    assert a[kr.STRAIN] == pytest.approx(sim.strain_energy(), rel=1e-12)
    c = sim.contacts()  # the contact slots the reduction visits, overlaps at the current positions
    u = c["overlap"][c["overlap"] > 0]
    assert u.size > 1000
    assert a[kr.OVERLAP_MAX] == u.max()
    assert a[kr.OVERLAP_SUM] == pytest.approx(2.0 * u.sum(), rel=1e-12)  # both ends count
    assert a[kr.N_CONTACTS] == 2 * u.size
