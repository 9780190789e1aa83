"""Fused contact gather and integration: one kernel per particle instead of two.

With no force term between the contact forces and the integrator (plain DEM, the quick-min
relaxations of VEM), the per-particle gather (kernels/contacts.gather_particle) and the
integrator step run in one kernel. Other threads still read this step's positions of their
partners, so the new position goes to the other buffer of a pair (ping-pong: the engine
swaps them after the step, warpgel/engine/simulation.py). The arithmetic is that of the two
separate kernels, so results are the same to the bit; f and t are stored as before.
"""

import warp as wp

from .contacts import gather_particle
from .integrate import commit_into, damped_step, finite
from .regcap import step_kernel
from .relax import quickmin_step
from .tables import Candidates, ContactRows, Particles

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@step_kernel
def gather_damped(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    status: wp.array(dtype=wp.int32),
    alpha: wp.float64,
    dt: wp.float64,
    half_skin: wp.float64,
    rebuild: wp.array(dtype=wp.int32),
    x_out: wp.array(dtype=wp.vec3d),
):
    """gather_contacts + integrate (damped leapfrog), the position into x_out."""
    i = wp.tid()
    q = gather_particle(P, N, C, L, periodic, status, i)
    P.f[i] = q.f
    P.t[i] = q.t
    xi = damped_step(P, i, q.f, q.t, alpha, dt)
    ok = finite(xi) and finite(P.v[i]) and finite(P.w[i])
    commit_into(x_out, i, xi, ok, P, N, half_skin, L, periodic, rebuild, status)


@step_kernel
def gather_quickmin(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    status: wp.array(dtype=wp.int32),
    dt: wp.float64,
    half_skin: wp.float64,
    rebuild: wp.array(dtype=wp.int32),
    x_out: wp.array(dtype=wp.vec3d),
):
    """gather_contacts + quickmin_integrate, the position into x_out."""
    i = wp.tid()
    q = gather_particle(P, N, C, L, periodic, status, i)
    P.f[i] = q.f
    P.t[i] = q.t
    xi = quickmin_step(P, i, q.f, q.t, dt)
    ok = finite(xi) and finite(P.v[i]) and finite(P.w[i])
    commit_into(x_out, i, xi, ok, P, N, half_skin, L, periodic, rebuild, status)
