"""Relaxation observables reduced on the device (Simulation.observe, used by protocols.Relax)
and the quick-min integrator kernel (warpgel.engine.QuickMin).

`relax_partials` runs P threads; thread p visits the particles of ids p, p + P, p + 2P, ...
(wherever a spatial re-sort stored them: P.rank) and writes one row of partial sums.
`relax_fold` then folds the rows in levels: row g of a level is the sum (max for
OVERLAP_MAX) of rows g F .. g F + F - 1 of the level before, left to right, until one row is
left (F = FAN_IN). Every thread's chain of dependent loads is short (a few particles, then F
rows) where one thread per column summing all P rows was a chain of P; the order is fixed by
P and F alone. Both are gather-style (no atomics), so every stop decision is
bit-reproducible on any device and storage order, and only NCOL numbers travel to the host
per convergence check.

Only particles whose kind bit is set in `kind_mask` are counted (their contacts with any
partner count).
"""

import warp as wp

from .contacts import BONDED, has, kind_selected, partner, series
from .integrate import commit_position, external_force, finite
from .space import min_image
from .tables import Candidates, ContactRows, Particles, inv_inertia_of, inv_mass_of, kn_of, ks_of, rank_of

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)

# columns of the reduced (NCOL,) vector
NET_FORCE_TOUCHING = wp.constant(0)  # sum |F_net| over free selected particles touching something [N]
N_TOUCHING = wp.constant(1)  # number of such particles
NET_FORCE_FREE = wp.constant(2)  # sum |F_net| over all free selected particles [N]
N_FREE = wp.constant(3)  # number of free selected particles
CONTACT_FORCE = wp.constant(4)  # sum over force-carrying contact ends of |Fn + Fs| [N]
N_CONTACTS = wp.constant(5)  # number of force-carrying contact ends (touching or bonded)
OVERLAP_SUM = wp.constant(6)  # sum of positive overlaps [m]
OVERLAP_MAX = wp.constant(7)  # largest positive overlap [m] (reduced with max)
KINETIC = wp.constant(8)  # translational + rotational kinetic energy [J]
STRAIN = wp.constant(9)  # elastic energy of the contacts, half per end [J]
N_SELECTED = wp.constant(10)  # number of selected particles
NCOL = 11


@wp.kernel
def relax_partials(
    P: Particles,
    C: ContactRows,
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
    l = int(p)
    while l < n:
        i = rank_of(P, l)
        if kind_selected(kind_mask, P.kind[i]):
            nc = zero
            for s in range(C.fill[i]):
                q = C.slot[i, s]
                if q >= 0:
                    j = partner(C, q, i)
                    d = min_image(P.x[j] - P.x[i], L, periodic)
                    U = P.radius[i] + P.radius[j] - wp.length(d)
                    if U > zero or has(C.state[q], BONDED):
                        kn_pair = series(kn_of(P, i), kn_of(P, j))
                        ks_pair = series(ks_of(P, i), ks_of(P, j))
                        fn = kn_pair * U
                        fsv = C.fs[q]
                        fs2 = wp.dot(fsv, fsv)
                        fc += wp.sqrt(fn * fn + fs2)
                        nc += one
                        if kn_pair > zero:
                            e += quarter * fn * fn / kn_pair
                        if ks_pair > zero:
                            e += quarter * fs2 / ks_pair
                        if U > zero:
                            usum += U
                            umax = wp.max(umax, U)
            ncon += nc
            if inv_mass_of(P, i) > zero:
                ke += wp.float64(0.5) * wp.dot(P.v[i], P.v[i]) / inv_mass_of(P, i)
            if inv_inertia_of(P, i) > zero:
                ke += wp.float64(0.5) * wp.dot(P.w[i], P.w[i]) / inv_inertia_of(P, i)
            if P.motion[i] == wp.int8(0):
                fnet = wp.length(P.f[i] + external_force(P, i))
                ffree += fnet
                nfree += one
                if nc > zero:
                    ftouch += fnet
                    ntouch += one
            nsel += one
        l += stride
    partial[p, NET_FORCE_TOUCHING] = ftouch
    partial[p, N_TOUCHING] = ntouch
    partial[p, NET_FORCE_FREE] = ffree
    partial[p, N_FREE] = nfree
    partial[p, CONTACT_FORCE] = fc
    partial[p, N_CONTACTS] = ncon
    partial[p, OVERLAP_SUM] = usum
    partial[p, OVERLAP_MAX] = umax
    partial[p, KINETIC] = ke
    partial[p, STRAIN] = e
    partial[p, N_SELECTED] = nsel


FAN_IN = 32  # rows folded into one by a relax_fold thread


@wp.kernel
def relax_fold(inp: wp.array2d(dtype=wp.float64), fan_in: int, out: wp.array2d(dtype=wp.float64)):
    g, c = wp.tid()
    first = g * fan_in
    last = wp.min(first + fan_in, inp.shape[0])
    s = inp[first, c]
    for r in range(first + 1, last):
        if c == OVERLAP_MAX:
            s = wp.max(s, inp[r, c])
        else:
            s += inp[r, c]
    out[g, c] = s


@wp.kernel
def relax_rule(
    obs: wp.array2d(dtype=wp.float64),
    force_ratio: wp.float64,
    overlap_at: wp.float64,
    kinetic_at: wp.float64,
    use_mean_overlap: int,
    loop: wp.array(dtype=wp.int32),
):
    """Clear loop[0] when a stop rule of protocols.Relax holds for the reduced row obs[0]:
    the host's `measure` + `Relax.rule` on the same numbers (force_ratio < 0 or overlap_at
    < 0: that rule is off), in the same float64 operations, so both decide alike."""
    zero = wp.float64(0.0)
    n = wp.max(obs[0, N_SELECTED], wp.float64(1.0))
    total_c = obs[0, N_CONTACTS]
    ratio = zero
    mean_u = zero
    if total_c > zero:
        mean_fc = obs[0, CONTACT_FORCE] / total_c
        num = zero
        if obs[0, N_TOUCHING] > zero:
            num = obs[0, NET_FORCE_TOUCHING] / obs[0, N_TOUCHING]
        if mean_fc > zero:
            ratio = num / mean_fc
        mean_u = obs[0, OVERLAP_SUM] / total_c
    if force_ratio >= zero and total_c / n > zero and ratio <= force_ratio:
        loop[0] = 0
    u = obs[0, OVERLAP_MAX]
    if use_mean_overlap != 0:
        u = mean_u
    if overlap_at >= zero and u <= overlap_at and obs[0, KINETIC] / n <= kinetic_at:
        loop[0] = 0


@wp.kernel
def quickmin_integrate(
    P: Particles,
    N: Candidates,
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
    xi = quickmin_step(P, i, P.f[i], P.t[i], dt)
    ok = finite(xi) and finite(P.v[i]) and finite(P.w[i])
    commit_position(i, xi, ok, P, N, half_skin, L, periodic, rebuild, status)


@wp.func
def quickmin_step(P: Particles, i: int, f: wp.vec3d, t: wp.vec3d, dt: wp.float64) -> wp.vec3d:
    """The quick-min update of v, w of particle i from its force f [N] (plus f_ext) and torque
    t [N m] (integrated particles only); returns x + v dt [m] (not wrapped)."""
    zero = wp.float64(0.0)
    vi = P.v[i]
    wi = P.w[i]
    if P.motion[i] == wp.int8(0):
        F = f + external_force(P, i)
        T = t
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
        vi = vi + F * (inv_mass_of(P, i) * dt)
        wi = wi + T * (inv_inertia_of(P, i) * dt)
        P.v[i] = vi
        P.w[i] = wi
    return P.x[i] + vi * dt
