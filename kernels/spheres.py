"""Measurement spheres (PFC3D style): porosity-corrected average of per-particle stresses.

For a sphere of centre X and radius R (volume V_R) and the particles p of the selected kinds
whose centres lie inside it (|x_p - X| < R, minimum image)::

    sigma_R = (1 - n) / sum_p V_p * sum_p sigma_p V_p,      1 - n = V_mat / V_R

with V_p = 4/3 pi r_p^3, sigma_p V_p = sum_c (x_c - x_p) (x) F_c (kernels/stress.py) and
V_mat the volume of the selected particles inside the sphere: the exact ball-sphere
intersection (lens) volume summed over every selected particle that touches the sphere,
ball-ball overlaps not subtracted (they are ~(U/r)^2 of a ball). Sources: Itasca, PFC3D
manual, Theory and Background, "Measurement logic" (the (1 - n) correction of the
measurement-sphere stress); porosity as in Itasca PFC 7 "Measured Quantities".

Gather form: `sphere_partials` runs M x P threads; thread (m, p) visits particles p, p + P,
p + 2P, ... and writes one partial row; `sphere_reduce` sums the P rows of each sphere in a
fixed order. No atomics, float64 throughout: bit-reproducible on any device.
"""

import warp as wp

from .space import min_image
from .tables import Particles

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)

PI = wp.constant(wp.float64(3.141592653589793))


@wp.func
def ball_volume(r: wp.float64) -> wp.float64:
    return wp.float64(4.0) / wp.float64(3.0) * PI * r * r * r


@wp.func
def lens_volume(R: wp.float64, r: wp.float64, d: wp.float64) -> wp.float64:
    """Intersection volume [m^3] of spheres of radii R and r whose centres are d apart."""
    if d >= R + r:
        return wp.float64(0.0)
    if d <= wp.abs(R - r):
        return ball_volume(wp.min(R, r))
    s = R + r - d
    return (
        PI
        * s
        * s
        * (d * d + wp.float64(2.0) * d * (R + r) - wp.float64(3.0) * (R - r) * (R - r))
        / (wp.float64(12.0) * d)
    )


@wp.kernel
def sphere_partials(
    P: Particles,
    sigma_v: wp.array(dtype=wp.mat33d),
    centre: wp.array(dtype=wp.vec3d),
    sphere_radius: wp.array(dtype=wp.float64),
    L: wp.vec3d,
    periodic: wp.vec3i,
    kind_mask: int,
    n: int,
    part_s: wp.array2d(dtype=wp.mat33d),
    part_v: wp.array2d(dtype=wp.vec3d),
):
    """Row (m, p): sum of sigma_p V_p [N m], of V_p [m^3] and count over centres inside
    sphere m, and the solid volume inside it [m^3], over particles p, p + P, ..."""
    m, p = wp.tid()
    stride = part_s.shape[1]
    X = centre[m]
    R = sphere_radius[m]
    s = wp.mat33d()
    v_in = wp.float64(0.0)
    v_mat = wp.float64(0.0)
    count = wp.float64(0.0)
    i = int(p)
    while i < n:
        if ((kind_mask >> int(P.kind[i])) & 1) != 0:
            d = wp.length(min_image(P.x[i] - X, L, periodic))
            r = P.radius[i]
            v_mat += lens_volume(R, r, d)
            if d < R:
                s = s + sigma_v[i]
                v_in += ball_volume(r)
                count += wp.float64(1.0)
        i += stride
    part_s[m, p] = s
    part_v[m, p] = wp.vec3d(v_in, v_mat, count)


@wp.kernel
def sphere_reduce(
    part_s: wp.array2d(dtype=wp.mat33d),
    part_v: wp.array2d(dtype=wp.vec3d),
    out_s: wp.array(dtype=wp.mat33d),
    out_v: wp.array(dtype=wp.vec3d),
):
    """Sum the partial rows of sphere m in row order."""
    m = wp.tid()
    s = wp.mat33d()
    v = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    for p in range(part_s.shape[1]):
        s = s + part_s[m, p]
        v = v + part_v[m, p]
    out_s[m] = s
    out_v[m] = v
