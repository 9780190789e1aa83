"""Per-particle stress from contact forces: sigma_i = (1 / V_i) sum_c (x_c - x_i) (x) F_c.

Tension positive; F_c is the force on particle i at contact c. Summed in float64. The box
average is a reduction over these (warpgel.engine.observables).
"""

import warp as wp

from .contacts import BONDED, has, series
from .space import min_image
from .tables import ContactRows, Particles, kn_of

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@wp.kernel
def particle_stress(
    P: Particles,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    out: wp.array(dtype=wp.mat33d),
):
    """out[i] = sum over contacts of (branch vector) outer (force on i) [N m]; divide by V_i
    for the particle stress [Pa]."""
    i = wp.tid()
    s_i = wp.mat33d()
    for s in range(C.fill[i]):
        p = C.slot[i, s]
        if p >= 0:
            a = C.pa[p]
            b = C.pb[p]
            d = min_image(P.x[b] - P.x[a], L, periodic)
            dist = wp.length(d)
            U = P.radius[a] + P.radius[b] - dist
            if (U > wp.float64(0.0) or has(C.state[p], BONDED)) and dist > wp.float64(0.0):
                n = d / dist
                F = -n * (series(kn_of(P, a), kn_of(P, b)) * U) + C.fs[p]  # on a
                if i == a:
                    s_i = s_i + wp.outer(n * (P.radius[a] - wp.float64(0.5) * U), F)
                else:
                    s_i = s_i + wp.outer(-n * (P.radius[b] - wp.float64(0.5) * U), -F)
    out[i] = s_i
