"""The engine's seams: a ForceTerm or Integrator written against the protocol plugs in, wrong
types are refused, the default integrator is a real object, the contact tolerance is eps,
the relaxation probe belongs to the simulation, and importing compiles nothing."""

import subprocess
import sys
import warnings

import numpy as np
import pytest
import warp as wp

import warpgel as wg
from warpgel.engine import ContactModel, DampedLeapfrog, ForceTerm, Integrator, Simulation, StepContext
from warpgel.errors import InputError

from .helpers import R, mass, random_packing


@wp.kernel
def _add_force(f: wp.array(dtype=wp.vec3d), g: wp.vec3d):
    i = wp.tid()
    f[i] = f[i] + g


class ConstantForce:
    """A ForceTerm written against the protocol only: adds the force g [N] to every particle."""

    def __init__(self, g):
        self.g = tuple(float(c) for c in g)
        self.calls = 0

    def apply(self, ctx: StepContext) -> None:
        assert isinstance(ctx, StepContext)
        self.calls += 1
        wp.launch(_add_force, ctx.n, inputs=[ctx.particles.f, wp.vec3d(*self.g)], device=ctx.device)

    def launch_key(self) -> tuple:
        return self.g


def _lone_particle(alpha=0.0):
    L = 50 * R
    s = wg.Structure(np.array([[L / 2, L / 2, L / 2]]), R, wg.Box.cube(L))
    return Simulation(s, ContactModel(damping=alpha), device="cpu")


def test_a_force_term_written_against_the_protocol_is_called_every_step():
    sim = _lone_particle()
    F = np.array([2e-9, -1e-9, 0.5e-9])
    term = ConstantForce(F)
    assert isinstance(term, ForceTerm)
    sim.add_force(term)
    x0 = sim.positions[0]
    n = 40
    sim.run(n, chunk=16)
    assert term.calls == n
    # leapfrog from rest: v_n = n a dt, x_n = x_0 + a dt^2 n (n + 1) / 2, a = F / m
    a = F / mass()
    np.testing.assert_allclose(sim.velocities[0], n * a * sim.dt, rtol=1e-12)
    # (the displacement is ~1e-5 of the coordinates: round-off of x limits the comparison)
    np.testing.assert_allclose(sim.positions[0] - x0, a * sim.dt**2 * n * (n + 1) / 2, rtol=1e-6)
    # its launch scalars are part of the graph key
    key = sim._launch_key()
    term.g = (0.0, 0.0, 1e-12)
    assert sim._launch_key() != key


def test_the_default_integrator_is_a_damped_leapfrog_object():
    sim = _lone_particle(alpha=0.3)
    assert type(sim.integrator) is DampedLeapfrog and isinstance(sim.integrator, Integrator)
    other = _lone_particle(alpha=0.0)
    other.integrator = DampedLeapfrog(damping=0.3)  # explicit alpha = the model's
    for s in (sim, other):
        s.set_external_force((1e-12, -2e-12, 0.0))
        s.run(30)
    np.testing.assert_array_equal(sim.velocities, other.velocities)
    np.testing.assert_array_equal(sim.positions, other.positions)
    with pytest.raises(InputError, match="damping"):
        DampedLeapfrog(damping=1.0)


@pytest.mark.parametrize("bad", [None, "quickmin", object()])
def test_wrong_integrator_types_are_refused(bad):
    sim = _lone_particle()
    with pytest.raises(InputError, match="Integrator protocol.*DampedLeapfrog"):
        sim.integrator = bad
    assert type(sim.integrator) is DampedLeapfrog
    with pytest.raises(InputError, match="ForceTerm protocol"):
        sim.add_force(bad)


def test_eps_is_the_tolerance_and_tolerance_still_works_with_a_warning():
    def sim():
        return Simulation(random_packing(n=150, phi=0.4, seed=4), ContactModel(), device="cpu")

    a, b = sim(), sim()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nb = a.install_bonds(eps=0.02)
        z = a.coordination(eps=0.02)
        zs = a.coordination_numbers(eps=0.02)
    with pytest.warns(DeprecationWarning, match="install_bonds.*eps="):
        assert b.install_bonds(tolerance=0.02) == nb > 0
    with pytest.warns(DeprecationWarning, match="coordination.*eps="):
        assert b.coordination(tolerance=0.02) == z
    with pytest.warns(DeprecationWarning, match="coordination_numbers.*eps="):
        np.testing.assert_array_equal(b.coordination_numbers(tolerance=0.02), zs)


def test_coordination_device_and_host_paths_agree():
    s = random_packing(n=200, phi=0.45, seed=6)
    kind = np.zeros(s.n, dtype=np.int8)
    kind[::3] = 1
    s = wg.Structure(s.positions, s.radii, s.box, kind)
    sim = Simulation(s, ContactModel(), device="cpu", reach=0.1 * R)
    for eps in (0.0, 0.01, 0.05):  # 2 eps r_max <= reach: both paths are available
        for kinds in ((0,), (1,), None):
            dev = sim.coordination_numbers(eps, kinds, method="device")
            host = sim.coordination_numbers(eps, kinds, method="host")
            np.testing.assert_array_equal(dev, host)
    assert dev.sum() > 0 and len(sim.coordination_numbers(kinds=(1,))) == np.count_nonzero(kind == 1)
    with pytest.raises(InputError, match="reach"):
        sim.coordination_numbers(0.2, method="device")  # 2 eps r_max = 0.4 R > reach
    with pytest.raises(InputError, match="auto, device, host"):
        sim.coordination_numbers(method="kdtree")


def test_coordination_device_path_beyond_the_reach_rebuilds_first_and_agrees_with_host():
    """No reach (void expansion): 2 eps r_max <= skin is counted on the device right after a
    rebuild, which the call makes. A lattice of gaps 0.25 R (> skin 0.2 R: no candidates)
    whose z-neighbours approach to gaps of 0.09 R without a rebuild (every particle moves
    0.08 R < skin / 2): the count equals the host path's, the run goes on bit-identically."""
    side, a0 = 6, 2.25 * R
    g = (np.arange(side) + 0.5) * a0
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)  # z fastest
    s = wg.Structure(x, R, wg.Box.cube(side * a0))
    a, b = (Simulation(s, ContactModel(damping=0.0), device="cpu") for _ in range(2))
    v = np.zeros((s.n, 3))
    steps = 40
    for sim in (a, b):
        sim.run(1)
        v[:, 2] = np.where(np.arange(s.n) % 2 == 0, 1.0, -1.0) * 0.08 * R / (steps * sim.dt)
        sim.velocities = v
        sim.run(steps)
    assert a.diagnostics.rebuilds == 1 and a.reach == 0.0 and a.skin == pytest.approx(0.2 * R)
    host = a.coordination_numbers(0.05, None, method="host")  # gap 0.09 R < 2 eps R = 0.1 R
    assert host.tolist() == [1.0] * s.n
    for eps in (0.0, 0.05, 0.1):
        dev = a.coordination_numbers(eps, None, method="device")
        np.testing.assert_array_equal(dev, a.coordination_numbers(eps, None, method="host"))
    a.run(steps)
    b.run(steps)
    np.testing.assert_array_equal(a.positions, b.positions)


def test_observe_uses_buffers_owned_by_the_simulation():
    from warpgel.kernels import relax as kr

    sim = Simulation(random_packing(n=100, phi=0.5), ContactModel(), device="cpu")
    sim.run(2)
    a = sim.observe()
    probe = sim._probe
    b = sim.observe(kinds=(0,))
    assert sim._probe is probe and not hasattr(sim, "_relax_probe")
    assert a.shape == (kr.NCOL,) and np.array_equal(a, b)
    assert a[kr.N_SELECTED] == 100 and a[kr.STRAIN] == pytest.approx(sim.strain_energy(), rel=1e-12)


def test_importing_warpgel_compiles_no_kernel(tmp_path):
    code = (
        "import sys, warpgel, warpgel.engine, warpgel.protocols, warpgel.protocols.coagulation.setup\n"
        "assert not [m for m in sys.modules if m.startswith('warpgel.kernels')]\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ok"
