"""studies/ch8_summary.py: the Fig. 8.4 calibration takes the two BD end structures only, and
its HE/HO ratio and kn fits follow from the rows."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[2] / "studies"))
import ch8_summary  # noqa: E402


def _row(family, value, seed, kn, gp):
    return {"family": family, "value": value, "seed": seed, "kn": kn, "G_prime_plateau": gp}


def _rows():
    rows = []
    for seed, (ho, he) in enumerate([(0.4e6, 2.6e6), (0.6e6, 2.8e6)]):  # Pa per 100 N/m
        for kn in (50.0, 100.0, 150.0):
            rows += [_row("bd", 0, seed, kn, ho * kn / 100), _row("bd", 15, seed, kn, he * kn / 100)]
        rows.append(_row("bd", 13, seed, 100.0, 9e6))  # a middle structure: not in Fig. 8.4
    rows.append(_row("vem", 1000, 1, 100.0, 7e6))
    return rows


def test_calibration_uses_the_end_structures_and_their_seed_means():
    ends = ch8_summary.bd_ends(_rows())
    assert {r["value"] for r in ends} == {0, 15} and len(ends) == 12
    cal = ch8_summary.calibration(_rows())
    assert (cal["ho_psi_mV"], cal["he_psi_mV"]) == (0, 15)
    for kn in ("50", "100", "150"):
        assert cal["he_ho_ratio"][kn] == pytest.approx(2.7 / 0.5, rel=1e-12)
    fit = cal["linear_fits"]["0"]
    assert fit["slope_Pa_per_N_m"] == pytest.approx(0.5e6 / 100, rel=1e-9)
    assert fit["intercept_Pa"] == pytest.approx(0.0, abs=1e-6) and fit["r2"] == pytest.approx(1.0)


def test_calibration_needs_two_bd_structures():
    assert ch8_summary.calibration([r for r in _rows() if r["value"] in (0, 1000)]) == {}
