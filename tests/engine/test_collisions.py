"""Analytic two-body collisions: restitution, contact time, Coulomb limit."""

import math

import numpy as np
import pytest

import warpgel as wg
from warpgel.engine import ContactModel, Simulation

from .helpers import R, mass


def _pair(device, v_rel, kn=1e3, ks=1e-2, mu=0.0, alpha=0.0, offset=0.0, dt_frac=0.01):
    """Two equal spheres approaching with relative velocity v_rel [m/s]; they touch after
    about 100 steps."""
    m_star = mass() / 2
    Kn = kn / 2
    dt = dt_frac * math.sqrt(m_star / Kn)
    L = 20 * R
    half = math.sqrt(R**2 - (offset / 2) ** 2) + 0.5 * abs(v_rel[0]) * 100 * dt
    x = np.array([[L / 2 - half, L / 2 - offset / 2, L / 2], [L / 2 + half, L / 2 + offset / 2, L / 2]])
    s = wg.Structure(x, R, wg.Box.cube(L, periodic=False))
    sim = Simulation(s, ContactModel(kn=kn, ks=ks, friction=mu, damping=alpha), device=device, dt=dt)
    v = np.zeros((2, 3))
    v[0] = 0.5 * np.asarray(v_rel)
    v[1] = -0.5 * np.asarray(v_rel)
    sim.velocities = v
    return sim, m_star, Kn


def test_head_on_restitution_and_contact_time(device):
    v0 = 0.02  # m/s
    sim, m_star, Kn = _pair(device, [v0, 0, 0])
    in_contact = 0
    for _ in range(1500):
        sim.step()
        x = sim.positions
        if np.linalg.norm(x[1] - x[0]) < 2 * R:
            in_contact += 1
    v = sim.velocities
    e = (v[1, 0] - v[0, 0]) / v0
    assert abs(e - 1.0) < 1e-3
    t_c = in_contact * sim.dt
    assert t_c == pytest.approx(math.pi * math.sqrt(m_star / Kn), rel=0.01)
    assert in_contact > 50  # the collision was resolved in time


def test_oblique_impact_respects_coulomb_limit(device):
    mu = 0.3
    # strong tangential component so the contact slides
    sim, *_ = _pair(device, [0.02, 0.03, 0.0], kn=1e3, ks=5e2, mu=mu)
    p0 = sim.velocities * mass()
    slid = False
    Kn = 1e3 / 2
    for _ in range(1500):
        x = sim.positions  # the force of this step is evaluated here
        sim.step()
        c = sim.contacts()
        if len(c["i"]):
            fs = np.linalg.norm(c["shear_force"][0])
            fn = Kn * (2 * R - np.linalg.norm(x[1] - x[0]))
            assert fs <= mu * fn * (1 + 1e-9) + 1e-18
            slid |= fs > 0.999 * mu * fn
    assert slid, "the contact never reached the friction limit"
    dp = sim.velocities * mass() - p0
    # impulse on particle 0: tangential part bounded by mu times the normal part
    assert abs(dp[0, 1]) <= mu * abs(dp[0, 0]) * (1 + 1e-6)
    assert abs(dp[0, 1]) > 0.5 * mu * abs(dp[0, 0])
    # spins were induced by the tangential force (torque = r x F)
    assert np.linalg.norm(sim.spins) > 0


def test_frictionless_oblique_impact_has_no_tangential_impulse(device):
    sim, *_ = _pair(device, [0.02, 0.0, 0.0], ks=5e2, mu=0.0, offset=0.5 * R)
    for _ in range(1500):
        sim.step()
    assert np.allclose(sim.spins, 0.0, atol=1e-20)
