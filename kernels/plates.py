"""Rheometer plates: prescribed plate velocity, and force / stress sums over particle groups.

`group[i]` labels particle i (-1 none, 0..G-1 a group, e.g. 0 sample, 1 lower plate, 2 upper
plate). Sums are gather-form partials (thread p visits particles p, p + P, ...) reduced in
row order: no atomics, float64, bit-reproducible.

`contact_force` is the force on particle i from its contact (pair p), evaluated like
kernels/stress.py: normal force from the current positions, shear force as stored at the
last force evaluation. Plate forces and particle stresses are therefore taken at the same
instant (the current positions), which keeps stress and imposed strain in phase.
"""

import warp as wp

from .contacts import BONDED, has, series
from .space import min_image
from .tables import ContactRows, Particles, kn_of

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@wp.kernel
def set_velocity(ids: wp.array(dtype=wp.int32), vel: wp.vec3d, v: wp.array(dtype=wp.vec3d)):
    """v[ids[k]] = vel [m/s] (the prescribed velocity of a rigid plate)."""
    k = wp.tid()
    v[ids[k]] = vel


@wp.func
def contact_force(
    i: int,
    p: int,
    P: Particles,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
) -> wp.vec3d:
    """Force on particle i from its contact p (a slot entry) [N] (zero if the pair is apart)."""
    a = C.pa[p]
    b = C.pb[p]
    d = min_image(P.x[b] - P.x[a], L, periodic)
    dist = wp.length(d)
    U = P.radius[a] + P.radius[b] - dist
    F = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    if (U > wp.float64(0.0) or has(C.state[p], BONDED)) and dist > wp.float64(0.0):
        F = -(d / dist) * (series(kn_of(P, a), kn_of(P, b)) * U) + C.fs[p]  # on a
        if i != a:
            F = -F
    return F


@wp.kernel
def group_force_partials(
    P: Particles,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    group: wp.array(dtype=wp.int32),
    n: int,
    part: wp.array2d(dtype=wp.vec3d),
):
    """part[p, g]: contact forces [N] summed over the group-g particles p, p + P, ..."""
    p = wp.tid()
    stride = part.shape[0]
    for g in range(part.shape[1]):
        part[p, g] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    i = int(p)
    while i < n:
        g = group[i]
        if g >= 0:
            F = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
            for s in range(C.fill[i]):
                p_s = C.slot[i, s]
                if p_s >= 0:
                    F = F + contact_force(i, p_s, P, C, L, periodic)
            part[p, g] = part[p, g] + F
        i += stride


@wp.kernel
def group_matrix_partials(
    values: wp.array(dtype=wp.mat33d),
    group: wp.array(dtype=wp.int32),
    n: int,
    part: wp.array2d(dtype=wp.mat33d),
):
    """part[p, g]: values (e.g. sigma_i V_i [N m]) summed over the group-g particles p, p + P, ..."""
    p = wp.tid()
    stride = part.shape[0]
    for g in range(part.shape[1]):
        part[p, g] = wp.mat33d()
    i = int(p)
    while i < n:
        g = group[i]
        if g >= 0:
            part[p, g] = part[p, g] + values[i]
        i += stride


@wp.kernel
def reduce_vectors(part: wp.array2d(dtype=wp.vec3d), out: wp.array(dtype=wp.vec3d)):
    g = wp.tid()
    s = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    for p in range(part.shape[0]):
        s = s + part[p, g]
    out[g] = s


@wp.kernel
def reduce_matrices(part: wp.array2d(dtype=wp.mat33d), out: wp.array(dtype=wp.mat33d)):
    g = wp.tid()
    s = wp.mat33d()
    for p in range(part.shape[0]):
        s = s + part[p, g]
    out[g] = s
