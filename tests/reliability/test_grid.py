"""Neighbour grids in boxes far larger than the particles: no int64 overflow of the cell
count (issue 13), coarse cells that still find every contact, a refusal past float64 range."""

from __future__ import annotations

import numpy as np
import pytest

import warpgel as wg
from warpgel.errors import InputError
from warpgel.grid import MAX_SPAN, cell_dims

D = 5e-7  # particle diameter [m]


def test_ordinary_boxes_keep_floor_l_over_cutoff():
    # dims_a = floor(L_a / cutoff) while the total stays below the target
    box = wg.Box((10.0, 7.5, 3.2))
    assert cell_dims(box, 1.0, None, 10**6).tolist() == [10, 7, 3]
    # coarsened evenly: 100^3 cells for a target of 1000 -> 100 / (1e6 / 1e3)^(1/3) = 10 per axis
    assert cell_dims(wg.Box(100.0), 1.0, None, 1000).tolist() == [10, 10, 10]


@pytest.mark.parametrize(
    "L",
    [
        (10.0, 10.0, 10.0),  # 2e7 cells per axis: 8e21 cells, beyond int64 (9.2e18)
        (1e5, 1e5, 1e5),  # 2e11 per axis
        (1e5, D * 3, D * 3),  # a long thin box: the coarsening falls on one axis
        (1e5, 1e5, D * 3),
    ],
)
def test_huge_boxes_are_coarsened_to_the_target(L):
    dims = cell_dims(wg.Box(L, periodic=False), 1.01 * D, None, 64)
    assert np.all(dims >= 1)
    assert np.prod(dims.astype(float)) <= 64  # at most the target, counted without overflow
    assert np.all(np.asarray(L) / dims >= 1.01 * D)  # cells no smaller than the cutoff


def test_a_box_beyond_float64_resolution_is_refused():
    # L / cutoff > 1e12: a position of size L resolves only L * 2.2e-16 > 2.2e-4 cutoffs
    box = wg.Box(MAX_SPAN * 2 * D)
    with pytest.raises(InputError, match="float64 positions cannot resolve contacts"):
        cell_dims(box, D, None, 64)


def _two_touching(L) -> wg.Structure:
    x = np.array([[L / 3, L / 3, L / 3], [L / 3 + 0.999 * D, L / 3, L / 3]])
    return wg.Structure(x, D / 2, wg.Box.cube(L))


def test_analysis_contacts_in_a_ten_metre_box():
    from warpgel.analysis.neighbors import contacts

    pairs = contacts(_two_touching(10.0), 0.01, device="cpu")  # centre distance 0.999 d < 1.01 d
    assert list(zip(pairs.i.tolist(), pairs.j.tolist(), strict=True)) == [(0, 1)]


def test_engine_contacts_in_a_ten_metre_box():
    from warpgel.engine import ContactModel, Simulation

    sim = Simulation(_two_touching(10.0), ContactModel(), device="cpu", dt=1e-30, safety=1.0, capacity=8)
    sim.step()
    c = sim.contacts()
    assert list(zip(c["i"].tolist(), c["j"].tolist(), strict=True)) == [(0, 1)]
    assert np.prod(sim.neighbors.grid.dims) <= 27  # coarse cells (target max(N, 27)), no overflow
