"""The DLVO gather inside the Brownian step (kernels/brownian.py dlvo_gather_bd,
BrownianIntegrator.apply_with): the same bits as the separate gather and step kernels,
taken only when the DLVO force is the step's last force term."""

import numpy as np
import pytest

import warpgel as wg

from .helpers import D0, bd_system, lattice


def _coagulating(device, fuse: bool, rigid: bool = False):
    x, L = lattice(6, 1.25 * D0, jitter=0.08 * D0, seed=4)  # 216 particles at phi ~ 0.27
    sim, force, integ = bd_system(x, L, wg.DLVO(surface_potential=0.0), device=device, seed=2, rigid=rigid)
    sim.fuse_terms = fuse
    return sim, integ


def test_the_fused_dlvo_step_gives_the_separate_kernels_bits(device):
    runs = []
    for fuse in (False, True):
        sim, integ = _coagulating(device, fuse)
        sim.run(1500)
        runs.append((sim, integ))
    (a, ia), (b, ib) = runs
    assert b.n_bonds > 20  # the 0 mV suspension coagulates: bonds form in the fused kernel
    assert a.n_bonds == b.n_bonds and np.array_equal(a.bonds(), b.bonds())
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.velocities, b.velocities)
    assert np.array_equal(a.state.f.numpy(), b.state.f.numpy())
    assert ia.steps == ib.steps == 1500


@pytest.mark.parametrize("rigid", [False, True])
def test_the_fused_step_is_taken_only_after_a_last_dlvo_term(rigid, monkeypatch):
    calls = []
    sim, integ = _coagulating("cpu", True, rigid=rigid)
    orig = type(integ).apply_with
    monkeypatch.setattr(type(integ), "apply_with", lambda self, ctx, t: (calls.append(t), orig(self, ctx, t)))
    sim.run(3)
    assert len(calls) == (0 if rigid else 3)  # with bending last, the DLVO gather stays apart
