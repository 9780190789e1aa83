"""Central-difference (leapfrog) integration with Cundall local damping (thesis eq. 3.5, 3.6).

Velocities and spins live at half steps: v(t + dt/2) = v(t - dt/2) + dt (F + Fd) / m,
x(t + dt) = x(t) + dt v(t + dt/2), with Fd_k = -alpha |F_k| sign(v_k) per degree of freedom,
sign taken from v(t - dt/2). Particles with motion != 0 keep their prescribed v and w.
"""

import warp as wp

from .space import min_image, wrap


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
def commit_position(
    i: int,
    xi: wp.vec3d,
    finite: bool,
    x: wp.array(dtype=wp.vec3d),
    radius: wp.array(dtype=wp.float64),
    x_ref: wp.array(dtype=wp.vec3d),
    r_ref: wp.array(dtype=wp.float64),
    half_skin: wp.float64,
    L: wp.vec3d,
    periodic: wp.vec3i,
    rebuild: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    """Every integrator's last duty: flag a non-finite state (status 3) or an exit from a closed
    axis (status 4), store the wrapped position, and request a neighbour rebuild once the
    particle moved (or grew) more than half the skin since the last one."""
    if not finite:
        wp.atomic_max(status, 3, i + 1)
    for a in range(3):
        if periodic[a] == 0 and (xi[a] < wp.float64(0.0) or xi[a] > L[a]):
            wp.atomic_max(status, 4, i + 1)
    xw = wrap(xi, L, periodic)
    x[i] = xw
    moved = wp.length(min_image(xw - x_ref[i], L, periodic)) + wp.max(radius[i] - r_ref[i], wp.float64(0.0))
    if moved > half_skin:
        rebuild[0] = 1


@wp.kernel
def integrate(
    x: wp.array(dtype=wp.vec3d),
    v: wp.array(dtype=wp.vec3d),
    w: wp.array(dtype=wp.vec3d),
    f: wp.array(dtype=wp.vec3d),
    t: wp.array(dtype=wp.vec3d),
    f_ext: wp.array(dtype=wp.vec3d),
    inv_mass: wp.array(dtype=wp.float64),
    inv_inertia: wp.array(dtype=wp.float64),
    motion: wp.array(dtype=wp.int8),
    radius: wp.array(dtype=wp.float64),
    x_ref: wp.array(dtype=wp.vec3d),
    r_ref: wp.array(dtype=wp.float64),
    alpha: wp.float64,
    dt: wp.float64,
    half_skin: wp.float64,
    L: wp.vec3d,
    periodic: wp.vec3i,
    rebuild: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    i = wp.tid()
    vi = v[i]
    wi = w[i]
    if motion[i] == wp.int8(0):
        F = damp(f[i] + f_ext[i], vi, alpha)
        T = damp(t[i], wi, alpha)
        vi = vi + F * (inv_mass[i] * dt)
        wi = wi + T * (inv_inertia[i] * dt)
        v[i] = vi
        w[i] = wi
    xi = x[i] + vi * dt
    ok = wp.isfinite(xi) and wp.isfinite(vi) and wp.isfinite(wi)
    commit_position(i, xi, ok, x, radius, x_ref, r_ref, half_skin, L, periodic, rebuild, status)


@wp.kernel
def kinetic(
    v: wp.array(dtype=wp.vec3d),
    w: wp.array(dtype=wp.vec3d),
    inv_mass: wp.array(dtype=wp.float64),
    inv_inertia: wp.array(dtype=wp.float64),
    ke_t: wp.array(dtype=wp.float64),
    ke_r: wp.array(dtype=wp.float64),
):
    """Per-particle translational and rotational kinetic energy [J] (0 for infinite mass)."""
    i = wp.tid()
    im = inv_mass[i]
    ii = inv_inertia[i]
    ke_t[i] = wp.float64(0.0)
    ke_r[i] = wp.float64(0.0)
    if im > wp.float64(0.0):
        ke_t[i] = wp.float64(0.5) * wp.dot(v[i], v[i]) / im
    if ii > wp.float64(0.0):
        ke_r[i] = wp.float64(0.5) * wp.dot(w[i], w[i]) / ii


@wp.kernel
def zero_velocities(
    v: wp.array(dtype=wp.vec3d), w: wp.array(dtype=wp.vec3d), motion: wp.array(dtype=wp.int8)
):
    i = wp.tid()
    if motion[i] == wp.int8(0):
        v[i] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
        w[i] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
