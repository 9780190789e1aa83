"""Central-difference (leapfrog) integration with Cundall local damping (thesis eq. 3.5, 3.6).

Velocities and spins live at half steps: v(t + dt/2) = v(t - dt/2) + dt (F + Fd) / m,
x(t + dt) = x(t) + dt v(t + dt/2), with Fd_k = -alpha |F_k| sign(v_k) per degree of freedom,
sign taken from v(t - dt/2). Particles with motion != 0 keep their prescribed v and w.

Every integrator kernel (here, kernels/relax.py, kernels/brownian.py) has the argument list
(P, N, <its own parameters>, half_skin, L, periodic, rebuild, status) and ends with
`commit_position` (warpgel.engine.integrators.launch writes that list once).
"""

import warp as wp

from .space import min_image, wrap
from .status import LEFT_BOX, NON_FINITE
from .tables import Candidates, Particles, inv_inertia_of, inv_mass_of

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@wp.func
def damp(F: wp.vec3d, vel: wp.vec3d, alpha: wp.float64) -> wp.vec3d:
    out = F
    for k in range(3):
        s = wp.float64(0.0)
        if vel[k] > wp.float64(0.0):
            s = wp.float64(1.0)
        elif vel[k] < wp.float64(0.0):
            s = wp.float64(-1.0)
        out[k] = F[k] - alpha * wp.abs(F[k]) * s
    return out


@wp.func
def finite(a: wp.vec3d) -> bool:
    """Every component of a is finite: a - a is +0 for finite components and NaN otherwise,
    and a sum with a NaN is NaN (no overflow: the terms are zeros). The same answer as
    wp.isfinite without its library call per component on the CPU backend."""
    d = a - a
    return d[0] + d[1] + d[2] == wp.float64(0.0)


@wp.func
def external_force(P: Particles, i: int) -> wp.vec3d:
    """f_ext of particle i [N]: +0 while none is set (P.f_ext is then one zero entry), the
    same value, bit for bit, as a zeroed (N,) array would give."""
    if P.f_ext.shape[0] == P.x.shape[0]:
        return P.f_ext[i]
    return wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))


@wp.func
def commit_position(
    i: int,
    xi: wp.vec3d,
    finite: bool,
    P: Particles,
    N: Candidates,
    half_skin: wp.float64,
    L: wp.vec3d,
    periodic: wp.vec3i,
    rebuild: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    """Every integrator's last duty: flag a non-finite state (status NON_FINITE) or an exit
    from a closed axis (LEFT_BOX), store the wrapped position, and request a neighbour rebuild
    once the particle moved (or grew) more than half the skin since the last one."""
    commit_into(P.x, i, xi, finite, P, N, half_skin, L, periodic, rebuild, status)


@wp.func
def commit_into(
    x_out: wp.array(dtype=wp.vec3d),
    i: int,
    xi: wp.vec3d,
    finite: bool,
    P: Particles,
    N: Candidates,
    half_skin: wp.float64,
    L: wp.vec3d,
    periodic: wp.vec3i,
    rebuild: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    """commit_position with the position stored into x_out (the fused kernels write the
    other position buffer: kernels/fused.py)."""
    if not finite:
        wp.atomic_max(status, NON_FINITE, i + 1)
    for a in range(3):
        if periodic[a] == 0 and (xi[a] < wp.float64(0.0) or xi[a] > L[a]):
            wp.atomic_max(status, LEFT_BOX, i + 1)
    xw = wrap(xi, L, periodic)
    x_out[i] = xw
    # radii change only between steps, and every change flags a rebuild (set_radii,
    # grow_kind): the displacement since the last rebuild is the whole criterion
    if wp.length(min_image(xw - N.x_ref[i], L, periodic)) > half_skin:
        rebuild[0] = 1


@wp.kernel
def integrate(
    P: Particles,
    N: Candidates,
    alpha: wp.float64,
    dt: wp.float64,
    half_skin: wp.float64,
    L: wp.vec3d,
    periodic: wp.vec3i,
    rebuild: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    """Damped central difference (module docstring)."""
    i = wp.tid()
    xi = damped_step(P, i, P.f[i], P.t[i], alpha, dt)
    ok = finite(xi) and finite(P.v[i]) and finite(P.w[i])
    commit_position(i, xi, ok, P, N, half_skin, L, periodic, rebuild, status)


@wp.func
def damped_step(
    P: Particles, i: int, f: wp.vec3d, t: wp.vec3d, alpha: wp.float64, dt: wp.float64
) -> wp.vec3d:
    """v, w of particle i advanced by its force f [N] (plus f_ext) and torque t [N m] with
    local damping alpha (integrated particles only); returns x + v dt [m] (not wrapped)."""
    vi = P.v[i]
    wi = P.w[i]
    if P.motion[i] == wp.int8(0):
        F = damp(f + external_force(P, i), vi, alpha)
        T = damp(t, wi, alpha)
        vi = vi + F * (inv_mass_of(P, i) * dt)
        wi = wi + T * (inv_inertia_of(P, i) * dt)
        P.v[i] = vi
        P.w[i] = wi
    return P.x[i] + vi * dt


@wp.kernel
def zero_velocities(P: Particles):
    """v = w = 0 for every integrated (motion 0) particle."""
    i = wp.tid()
    if P.motion[i] == wp.int8(0):
        P.v[i] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
        P.w[i] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))


@wp.kernel
def grow_kind(
    P: Particles,
    kind: wp.int8,
    radius: wp.float64,
    c_mass: wp.float64,
    scaling: wp.float64,
    floor: wp.float64,
    rebuild: wp.array(dtype=wp.int32),
):
    """Particles of `kind`: radius [m], m = max(c_mass r^3 scaling, floor) [kg] with
    c_mass = rho 4/3 pi, inverse mass and inertia 1 / (2/5 m r^2); flags a rebuild
    (warpgel/engine/growth.py)."""
    i = wp.tid()
    if i == 0:
        rebuild[0] = 1
    r = radius
    m = wp.max(c_mass * wp.pow(r, wp.float64(3.0)) * scaling, floor)
    per_particle = P.inv_mass.shape[0] == P.x.shape[0]
    k = int(kind)
    if P.kind[i] == kind:
        P.radius[i] = r
    if (per_particle and P.kind[i] == kind) or (not per_particle and i == 0 and k < P.inv_mass.shape[0]):
        q = i
        if not per_particle:  # a table by kind: its entry for `kind` (kernels.tables.at_kind)
            q = k
        P.inv_mass[q] = wp.float64(1.0) / m
        P.inv_inertia[q] = wp.float64(1.0) / (wp.float64(0.4) * m * r * r)
