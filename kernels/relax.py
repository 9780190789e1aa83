"""Relaxation observables reduced on the device (used by warpgel.protocols.Relax).

`relax_partials` runs P threads; thread p visits particles p, p + P, p + 2P, ... and writes
one row of partial sums. `relax_reduce` sums the P rows per column in a fixed order. Both
are gather-style (no atomics), so every stop decision is bit-reproducible on any device,
and only NCOL numbers travel to the host per convergence check.

Only particles whose kind bit is set in `kind_mask` are counted (their contacts with any
partner count).
"""

import warp as wp

from .contacts import series
from .integrate import commit_position
from .space import min_image

# columns of the reduced (NCOL,) vector
NET_FORCE_TOUCHING = 0  # sum |F_net| over free selected particles with a force-carrying contact [N]
N_TOUCHING = 1  # number of such particles
NET_FORCE_FREE = 2  # sum |F_net| over all free selected particles [N]
N_FREE = 3  # number of free selected particles
CONTACT_FORCE = 4  # sum over force-carrying contacts of |Fn + Fs| [N] (each contact seen per end)
N_CONTACTS = 5  # number of force-carrying contact ends (touching or bonded)
OVERLAP_SUM = 6  # sum of positive overlaps [m]
OVERLAP_MAX = 7  # largest positive overlap [m] (reduced with max)
KINETIC = 8  # translational + rotational kinetic energy [J]
STRAIN = 9  # elastic energy of the contacts, half per end [J]
N_SELECTED = 10  # number of selected particles
NCOL = 11


@wp.kernel
def relax_partials(
    x: wp.array(dtype=wp.vec3d),
    v: wp.array(dtype=wp.vec3d),
    w: wp.array(dtype=wp.vec3d),
    f: wp.array(dtype=wp.vec3d),
    f_ext: wp.array(dtype=wp.vec3d),
    radius: wp.array(dtype=wp.float64),
    kn: wp.array(dtype=wp.float64),
    ks: wp.array(dtype=wp.float64),
    inv_mass: wp.array(dtype=wp.float64),
    inv_inertia: wp.array(dtype=wp.float64),
    motion: wp.array(dtype=wp.int8),
    kind: wp.array(dtype=wp.int8),
    partner: wp.array2d(dtype=wp.int32),
    fs_hist: wp.array2d(dtype=wp.vec3d),
    bond: wp.array2d(dtype=wp.int8),
    L: wp.vec3d,
    periodic: wp.vec3i,
    kind_mask: int,
    n: int,
    partial: wp.array2d(dtype=wp.float64),
):
    p = wp.tid()
    stride = partial.shape[0]
    zero = wp.float64(0.0)
    one = wp.float64(1.0)
    quarter = wp.float64(0.25)
    ftouch = zero
    ntouch = zero
    ffree = zero
    nfree = zero
    fc = zero
    ncon = zero
    usum = zero
    umax = zero
    ke = zero
    e = zero
    nsel = zero
    i = int(p)
    while i < n:
        k = int(kind[i])
        if ((kind_mask >> k) & 1) != 0:
            nc = zero
            for s in range(partner.shape[1]):
                j = partner[i, s]
                if j >= 0:
                    d = min_image(x[j] - x[i], L, periodic)
                    U = radius[i] + radius[j] - wp.length(d)
                    if U > zero or bond[i, s] != wp.int8(0):
                        Kn = series(kn[i], kn[j])
                        Ks = series(ks[i], ks[j])
                        fn = Kn * U
                        fsv = fs_hist[i, s]
                        fs2 = wp.dot(fsv, fsv)
                        fc += wp.sqrt(fn * fn + fs2)
                        nc += one
                        if Kn > zero:
                            e += quarter * fn * fn / Kn
                        if Ks > zero:
                            e += quarter * fs2 / Ks
                        if U > zero:
                            usum += U
                            umax = wp.max(umax, U)
            ncon += nc
            if inv_mass[i] > zero:
                ke += wp.float64(0.5) * wp.dot(v[i], v[i]) / inv_mass[i]
            if inv_inertia[i] > zero:
                ke += wp.float64(0.5) * wp.dot(w[i], w[i]) / inv_inertia[i]
            if motion[i] == wp.int8(0):
                fnet = wp.length(f[i] + f_ext[i])
                ffree += fnet
                nfree += one
                if nc > zero:
                    ftouch += fnet
                    ntouch += one
            nsel += one
        i += stride
    partial[p, 0] = ftouch
    partial[p, 1] = ntouch
    partial[p, 2] = ffree
    partial[p, 3] = nfree
    partial[p, 4] = fc
    partial[p, 5] = ncon
    partial[p, 6] = usum
    partial[p, 7] = umax
    partial[p, 8] = ke
    partial[p, 9] = e
    partial[p, 10] = nsel


@wp.kernel
def relax_reduce(partial: wp.array2d(dtype=wp.float64), out: wp.array(dtype=wp.float64)):
    c = wp.tid()
    s = wp.float64(0.0)
    for p in range(partial.shape[0]):
        if c == 7:
            s = wp.max(s, partial[p, c])
        else:
            s += partial[p, c]
    out[c] = s


@wp.kernel
def quickmin_integrate(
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
    dt: wp.float64,
    half_skin: wp.float64,
    L: wp.vec3d,
    periodic: wp.vec3i,
    rebuild: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    """Per-particle quick-min step (an energy minimiser, not dynamics): the velocity keeps only
    its component along the net force, and none if it points against it; then a leapfrog step.
    Free flight (F = 0) stops at once. Same wrapping / rebuild / status duties as
    kernels/integrate.integrate."""
    i = wp.tid()
    zero = wp.float64(0.0)
    vi = v[i]
    wi = w[i]
    if motion[i] == wp.int8(0):
        F = f[i] + f_ext[i]
        T = t[i]
        ff = wp.dot(F, F)
        vf = wp.dot(vi, F)
        if ff > zero and vf > zero:
            vi = F * (vf / ff)
        else:
            vi = wp.vec3d(zero, zero, zero)
        tt = wp.dot(T, T)
        wt = wp.dot(wi, T)
        if tt > zero and wt > zero:
            wi = T * (wt / tt)
        else:
            wi = wp.vec3d(zero, zero, zero)
        vi = vi + F * (inv_mass[i] * dt)
        wi = wi + T * (inv_inertia[i] * dt)
        v[i] = vi
        w[i] = wi
    xi = x[i] + vi * dt
    ok = wp.isfinite(xi) and wp.isfinite(vi) and wp.isfinite(wi)
    commit_position(i, xi, ok, x, radius, x_ref, r_ref, half_skin, L, periodic, rebuild, status)
