"""CUDA determinism: two identical GPU runs are bit-identical (captured graphs, neighbour
rebuilds, pair-table growth, bond breakage, DLVO bonding with rigid bonds), and neither a
spatial re-sort nor the fused step changes a GPU result."""

import numpy as np
import pytest

import warpgel as wg
from warpgel.engine import contacts as engine_contacts
from warpgel.engine.resort import reorder

from ..brownian.helpers import D0, bd_system, lattice
from .helpers import sheared_bonded


def _dem(resort: int = 0, fuse: bool = True):
    sim, _ = sheared_bonded(2000, "cuda", resort)
    sim.fuse = fuse
    sim.run(1024)
    return sim


def _equal(a, b):
    for name in ("positions", "velocities", "spins"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    np.testing.assert_array_equal(b.bonds(), a.bonds())
    assert a.broken_bonds == b.broken_bonds


@pytest.mark.cuda
def test_two_identical_gpu_dem_runs_are_bit_identical(monkeypatch):
    monkeypatch.setattr(engine_contacts, "PAIRS_PER_PARTICLE", 1)  # the pair table must grow
    a, b = _dem(), _dem()
    assert a.diagnostics.rebuilds > 2 and sum(a.broken_bonds.values()) > 0
    _equal(a, b)
    da, db = a.state_dict(), b.state_dict()
    for k in ("x", "v", "w", "partner", "fs", "bond", "status"):
        np.testing.assert_array_equal(db[k], da[k], err_msg=k)


@pytest.mark.cuda
def test_two_identical_gpu_brownian_runs_with_bonding_are_bit_identical():
    m = wg.DLVO(surface_potential=0.0)
    x, L = lattice(8, 1.1 * D0, jitter=0.04 * D0, seed=5)
    runs = [bd_system(x, L, m, seed=9, rigid=True, device="cuda")[0] for _ in range(2)]
    for sim in runs:
        sim.run(2048)
    assert runs[0].n_bonds > 100
    for name in ("positions", "spins"):
        np.testing.assert_array_equal(getattr(runs[1], name), getattr(runs[0], name), err_msg=name)
    np.testing.assert_array_equal(runs[1].bonds(), runs[0].bonds())


@pytest.mark.cuda
def test_gpu_resort_and_fused_step_change_no_result():
    plain = _dem()
    unfused = _dem(fuse=False)
    _equal(plain, unfused)
    resorted = _dem(resort=1)
    reorder(resorted, np.random.default_rng(4).permutation(resorted.n))
    plain.run(512)
    resorted.run(512)
    assert resorted.state.perm is not None
    _equal(plain, resorted)
