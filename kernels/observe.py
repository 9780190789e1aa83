"""Observables from the stored state (no history update): energies, contact export, gaps,
coordination and shell counts. Gather form: thread i writes only entries of particle i."""

import warp as wp

from .contacts import BONDED, has, is_bonded, kind_selected, partner, series
from .space import min_image
from .tables import Candidates, ContactRows, Particles, candidate, inv_inertia_of, inv_mass_of, kn_of, ks_of

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@wp.kernel
def kinetic(P: Particles, ke_t: wp.array(dtype=wp.float64), ke_r: wp.array(dtype=wp.float64)):
    """Per-particle translational and rotational kinetic energy [J] (0 for infinite mass)."""
    i = wp.tid()
    im = inv_mass_of(P, i)
    ii = inv_inertia_of(P, i)
    ke_t[i] = wp.float64(0.0)
    ke_r[i] = wp.float64(0.0)
    if im > wp.float64(0.0):
        ke_t[i] = wp.float64(0.5) * wp.dot(P.v[i], P.v[i]) / im
    if ii > wp.float64(0.0):
        ke_r[i] = wp.float64(0.5) * wp.dot(P.w[i], P.w[i]) / ii


@wp.kernel
def contact_observables(
    P: Particles,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    strain: wp.array(dtype=wp.float64),
    fsum: wp.array(dtype=wp.float64),
    ncontact: wp.array(dtype=wp.int32),
):
    """Per particle: half the strain energy of its contacts [J], sum of |contact force| [N],
    number of force-carrying contacts (from the stored state, no history update)."""
    i = wp.tid()
    e = wp.float64(0.0)
    fm = wp.float64(0.0)
    nc = int(0)
    for s in range(C.fill[i]):
        p = C.slot[i, s]
        if p >= 0:
            j = partner(C, p, i)
            d = min_image(P.x[j] - P.x[i], L, periodic)
            U = P.radius[i] + P.radius[j] - wp.length(d)
            kn_pair = series(kn_of(P, i), kn_of(P, j))
            ks_pair = series(ks_of(P, i), ks_of(P, j))
            fn = kn_pair * U
            if U > wp.float64(0.0) or has(C.state[p], BONDED):
                fsv = C.fs[p]
                fs2 = wp.dot(fsv, fsv)
                if kn_pair > wp.float64(0.0):
                    e += wp.float64(0.25) * fn * fn / kn_pair
                if ks_pair > wp.float64(0.0):
                    e += wp.float64(0.25) * fs2 / ks_pair
                fm += wp.sqrt(fn * fn + fs2)
                nc += 1
    strain[i] = e
    fsum[i] = fm
    ncontact[i] = nc


@wp.kernel
def export_contacts(
    P: Particles,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    fn_out: wp.array2d(dtype=wp.float64),
    overlap_out: wp.array2d(dtype=wp.float64),
):
    """Signed normal force magnitude (+ compression) [N] and overlap [m] per contact slot."""
    i = wp.tid()
    for s in range(C.slot.shape[1]):
        p = C.slot[i, s]
        if p >= 0:
            j = partner(C, p, i)
            d = min_image(P.x[j] - P.x[i], L, periodic)
            U = P.radius[i] + P.radius[j] - wp.length(d)
            overlap_out[i, s] = U
            fn_out[i, s] = series(kn_of(P, i), kn_of(P, j)) * U


@wp.kernel
def pair_gaps(
    P: Particles,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    gap: wp.array2d(dtype=wp.float64),
):
    """Surface gap [m] (negative = interpenetration) of every bonded slot (else 1e300)."""
    i = wp.tid()
    for s in range(C.slot.shape[1]):
        p = C.slot[i, s]
        g = wp.float64(1e300)
        if p >= 0 and has(C.state[p], BONDED):
            a = C.pa[p]
            b = C.pb[p]
            g = wp.length(min_image(P.x[b] - P.x[a], L, periodic)) - P.radius[a] - P.radius[b]
        gap[i, s] = g


@wp.kernel
def contact_counts(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    factor: wp.float64,
    kind_mask: wp.int32,
    out: wp.array(dtype=wp.int32),
):
    """Number of candidates j of i (both of a selected kind) with centre distance
    < factor (r_i + r_j) (coordination).

    Candidates cover every pair within the neighbour reach, so with factor - 1 below
    reach / (2 r_max) this is the full count, computed without leaving the device.
    """
    i = wp.tid()
    c = int(0)
    if kind_selected(kind_mask, P.kind[i]):
        for k in range(N.count[i]):
            p = candidate(N, i, k)
            if p < 0:
                continue
            j = partner(C, p, i)
            if kind_selected(kind_mask, P.kind[j]):
                a = wp.min(i, j)
                b = wp.max(i, j)
                r = wp.length(min_image(P.x[b] - P.x[a], L, periodic))
                if r < factor * (P.radius[a] + P.radius[b]):
                    c += 1
    out[i] = c


@wp.kernel
def unbonded_in_shell(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    r_lo: wp.float64,
    r_hi: wp.float64,
    out: wp.array(dtype=wp.int32),
):
    """Number of candidates j > i of i (each pair once), not bonded to it, with centre
    distance r_lo < r <= r_hi [m] (the secondary-minimum population of a BD check).

    The full count when the candidate rows hold every pair within r_hi, i.e. for
    r_hi <= 2 r_min + reach (warpgel.engine.observables.unbonded_in_shell)."""
    i = wp.tid()
    c = int(0)
    for k in range(N.count[i]):
        p = candidate(N, i, k)
        if p < 0:
            continue
        j = partner(C, p, i)
        if j > i and not is_bonded(C, p):
            r = wp.length(min_image(P.x[j] - P.x[i], L, periodic))
            if r > r_lo and r <= r_hi:
                c += 1
    out[i] = c
