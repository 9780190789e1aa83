"""Per-particle stress from contact forces: sigma_i = (1 / V_i) sum_c (x_c - x_i) (x) F_c.

Tension positive; F_c is the force on particle i at contact c. Summed in float64. The
measurement-sphere average (PFC3D) is a reduction over these (warpgel.engine).
"""

import warp as wp

from .contacts import series
from .space import min_image


@wp.kernel
def particle_stress(
    x: wp.array(dtype=wp.vec3d),
    radius: wp.array(dtype=wp.float64),
    kn: wp.array(dtype=wp.float64),
    partner: wp.array2d(dtype=wp.int32),
    fs_hist: wp.array2d(dtype=wp.vec3d),
    bond: wp.array2d(dtype=wp.int8),
    L: wp.vec3d,
    periodic: wp.vec3i,
    out: wp.array(dtype=wp.mat33d),
):
    """out[i] = sum over contacts of (branch vector) outer (force on i) [N m]; divide by V_i
    for the particle stress [Pa]."""
    i = wp.tid()
    s_i = wp.mat33d()
    for s in range(partner.shape[1]):
        j = partner[i, s]
        if j >= 0:
            a = wp.min(i, j)
            b = wp.max(i, j)
            d = min_image(x[b] - x[a], L, periodic)
            dist = wp.length(d)
            U = radius[a] + radius[b] - dist
            if (U > wp.float64(0.0) or bond[i, s] != 0) and dist > wp.float64(0.0):
                n = d / dist
                F = -n * (series(kn[a], kn[b]) * U) + fs_hist[i, s]  # on a
                if i == a:
                    s_i = s_i + wp.outer(n * (radius[a] - wp.float64(0.5) * U), F)
                else:
                    s_i = s_i + wp.outer(-n * (radius[b] - wp.float64(0.5) * U), -F)
    out[i] = s_i
