"""Inflection point of z(q), Phi_T (eq. 6.5) and the eq. 6.9 power law on synthetic data."""

import numpy as np
import pytest

from warpgel.analysis import inflection as infl
from warpgel.errors import InputError


def sigmoid(q, z0, dz, q0, w, c=0.0):
    return z0 + c * (q - q0) + dz / (1 + np.exp(-(q - q0) / w))


@pytest.mark.parametrize("q0,w,c", [(1.03, 0.03, 0.0), (0.65, 0.02, 0.8), (1.30, 0.05, 0.3)])
def test_inflection_recovers_sigmoid_with_noise(q0, w, c):
    rng = np.random.default_rng(7)
    q = np.arange(0.005, q0 + 0.4, 0.005)
    z = sigmoid(q, 0.8, 3.5, q0, w, c) + rng.normal(0, 0.05, q.size)
    res = infl.find_inflection(q, z)
    assert res.method == "logistic"
    assert res.q_i == pytest.approx(q0, abs=0.01)
    slope = 3.5 / (4 * w) + c
    assert res.slope_i == pytest.approx(slope, rel=0.1)
    assert res.z_i == pytest.approx(0.8 + 1.75, abs=0.1)
    assert res.q_i_err < 0.01


def test_inflection_order_and_duplicates_do_not_matter():
    rng = np.random.default_rng(1)
    q = np.arange(0.01, 1.5, 0.01)
    z = sigmoid(q, 1.0, 3.0, 1.0, 0.04) + rng.normal(0, 0.03, q.size)
    a = infl.find_inflection(q, z)
    perm = rng.permutation(q.size)
    b = infl.find_inflection(np.r_[q[perm], q[:3]], np.r_[z[perm], z[:3]])
    assert b.q_i == pytest.approx(a.q_i, abs=2e-3)


def test_no_rise_and_too_few_points_are_input_errors():
    q = np.linspace(0, 1, 50)
    with pytest.raises(InputError):
        infl.find_inflection(q, 3.0 - q)
    with pytest.raises(InputError):
        infl.find_inflection(q[:5], q[:5])


def test_phi_total_eq_6_5_and_consistency_of_eqs_6_4_6_5():
    assert infl.phi_total(0.0, 0.4, 0.5) == pytest.approx(0.4)
    assert infl.phi_total(1.0, 0.4, 0.5) == pytest.approx(0.6)
    # q_i n^(1/3) = 0.82 (eq. 6.4) at Phi_S = 0.4 gives Phi_T,i = 0.4 (1 + 0.82^3) = 0.62 (eq. 6.5)
    for n in (0.25, 0.5, 1.0, 2.0):
        q_i = 0.82 / n ** (1 / 3)
        assert infl.phi_total(q_i, 0.4, n) == pytest.approx(0.4 * (1 + 0.82**3), rel=1e-12)
    assert 0.4 * (1 + 0.82**3) == pytest.approx(0.62, abs=0.002)


def test_power_law_fit_recovers_beta():
    rng = np.random.default_rng(3)
    phi_i, z_i = 0.62, 3.8
    phi = np.linspace(phi_i + 0.002, phi_i + 0.15, 60)
    z = z_i + 5.0 * (phi - phi_i) ** 0.37 * (1 + rng.normal(0, 0.01, phi.size))
    pl = infl.fit_power_law(phi, z, phi_i, z_i)
    assert pl.beta == pytest.approx(0.37, abs=0.02)
    assert pl.amplitude == pytest.approx(5.0, rel=0.1)
    assert pl.r2 > 0.99
    with pytest.raises(InputError):
        infl.fit_power_law(phi[:3], z[:3], phi_i, z_i)


def test_analyze_z_of_q_keys():
    rng = np.random.default_rng(5)
    q = np.arange(0.005, 1.5, 0.005)
    z = sigmoid(q, 0.8, 3.5, 1.03, 0.03) + rng.normal(0, 0.03, q.size)
    out = infl.analyze_z_of_q(q, z, 0.4, 0.5)
    for k in ("q_i", "z_i", "slope_i", "phi_T_i", "q_i_n13", "beta"):
        assert np.isfinite(out[k])
    assert out["q_i_n13"] == pytest.approx(1.03 * 0.5 ** (1 / 3), abs=0.01)
    assert out["phi_T_i"] == pytest.approx(0.4 * (1 + out["q_i"] ** 3 * 0.5))


@pytest.mark.parametrize("log_y", [False, True])
def test_kink_law_recovers_eq_6_10_and_6_11(log_y):
    """Synthetic Figs. 6.7 / 6.8: the thesis' laws below Kc, a plateau above, with noise."""
    rng = np.random.default_rng(2)
    kn = np.repeat(10.0 ** np.arange(-8, 1), 2)
    kc = 5.4e-4
    if log_y:
        y = 410.3 * np.minimum(kn, kc) ** 0.2 * np.exp(rng.normal(0, 0.02, kn.size))  # eq. 6.11
    else:
        y = 0.02 * np.log(np.minimum(kn, kc)) + 1.16 + rng.normal(0, 0.003, kn.size)  # eq. 6.10
    f = infl.fit_kink_law(kn, y, log_y=log_y)
    assert f.a == pytest.approx(0.2 if log_y else 0.02, rel=0.1)
    assert np.log10(f.kc) == pytest.approx(np.log10(kc), abs=0.4)
    assert f(1e-6) == pytest.approx(410.3 * 1e-6**0.2 if log_y else 0.02 * np.log(1e-6) + 1.16, rel=0.03)
    assert f.plateau == pytest.approx(f(1.0))
    with pytest.raises(InputError, match="three"):
        infl.fit_kink_law([1e-4, 1e-4, 1e-2], [1.0, 1.0, 1.1])
