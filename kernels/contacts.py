"""Linear contact law (PFC3D style) with Coulomb slip and contact bonds, gather form.

Each contact is stored on both particles (mirror rows of the history table). Both copies
are updated with the same canonical arithmetic on the pair (a, b) = (min id, max id), so
they stay exact mirror images and no atomics are needed.

History row i, slot s: partner[i, s] (-1 = free), fs[i, s] (shear force on particle a from b,
global frame) [N], bond[i, s] (1 = bonded).
"""

import warp as wp

from .space import min_image


@wp.struct
class Material:
    """Contact-law parameters shared by all pairs."""

    friction: wp.float64  # Coulomb coefficient mu [-]
    bond_fn: wp.float64  # normal (tensile) bond strength [N]
    bond_fs: wp.float64  # shear bond strength [N]
    dt: wp.float64  # time step [s]


@wp.struct
class PairForce:
    """Result of one contact evaluation for the canonical pair (a, b)."""

    active: wp.int32  # 1 if the contact persists (touching or bonded)
    fn: wp.vec3d  # normal force on a [N]
    fs: wp.vec3d  # shear force on a [N]
    ca: wp.vec3d  # contact point relative to a [m]
    cb: wp.vec3d  # contact point relative to b [m]
    bonded: wp.int32
    broke: wp.int32  # 1 tensile, 2 shear failure this step


@wp.func
def series(ka: wp.float64, kb: wp.float64) -> wp.float64:
    s = ka + kb
    if s <= wp.float64(0.0):
        return wp.float64(0.0)
    return ka * kb / s


@wp.func
def pair_force(
    xa: wp.vec3d,
    xb: wp.vec3d,
    va: wp.vec3d,
    vb: wp.vec3d,
    wa: wp.vec3d,
    wb: wp.vec3d,
    ra: wp.float64,
    rb: wp.float64,
    kna: wp.float64,
    knb: wp.float64,
    ksa: wp.float64,
    ksb: wp.float64,
    fs_old: wp.vec3d,
    bonded_old: wp.int32,
    L: wp.vec3d,
    periodic: wp.vec3i,
    mat: Material,
) -> PairForce:
    """Contact force on a from b; the caller applies +/- to a and b."""
    out = PairForce()
    out.active = 0
    out.bonded = bonded_old
    out.broke = 0
    zero = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    out.fn = zero
    out.fs = zero
    out.ca = zero
    out.cb = zero
    d = min_image(xb - xa, L, periodic)
    dist = wp.length(d)
    U = ra + rb - dist  # overlap [m], negative = gap
    if (U <= wp.float64(0.0) and bonded_old == 0) or dist <= wp.float64(0.0):
        return out
    n = d / dist
    Kn = series(kna, knb)
    Ks = series(ksa, ksb)
    ca = n * (ra - wp.float64(0.5) * U)
    cb = -n * (rb - wp.float64(0.5) * U)
    vrel = (vb + wp.cross(wb, cb)) - (va + wp.cross(wa, ca))
    vs = vrel - n * wp.dot(vrel, n)
    # carry the old shear force into the current contact plane (keep its magnitude),
    # including the common twist about the normal
    mag = wp.length(fs_old)
    fs = fs_old - n * wp.dot(fs_old, n)
    twist = wp.float64(0.5) * wp.dot(wa + wb, n) * mat.dt
    fs = fs + wp.cross(n, fs) * twist
    m2 = wp.length(fs)
    if m2 > wp.float64(0.0):
        fs = fs * (mag / m2)
    fs = fs + vs * (Ks * mat.dt)
    fn_mag = Kn * U  # > 0 compression, < 0 tension (bonded only)
    bonded = bonded_old
    broke = int(0)
    if bonded != 0:
        if fn_mag < wp.float64(0.0) and -fn_mag >= mat.bond_fn:
            bonded = 0
            broke = 1
        elif wp.length(fs) >= mat.bond_fs:
            bonded = 0
            broke = 2
    if bonded == 0:
        if U <= wp.float64(0.0):
            # tensile failure or a gap: both components vanish, the contact ends
            out.broke = broke
            out.bonded = 0
            return out
        limit = mat.friction * fn_mag
        fsm = wp.length(fs)
        if fsm > limit:
            if fsm > wp.float64(0.0):
                fs = fs * (limit / fsm)
    out.active = 1
    out.fn = -n * fn_mag
    out.fs = fs
    out.ca = ca
    out.cb = cb
    out.bonded = bonded
    out.broke = broke
    return out


@wp.func
def find_slot(partner: wp.array2d(dtype=wp.int32), i: int, j: int) -> int:
    for s in range(partner.shape[1]):
        if partner[i, s] == j:
            return s
    return -1


@wp.kernel
def contact_forces(
    x: wp.array(dtype=wp.vec3d),
    v: wp.array(dtype=wp.vec3d),
    w: wp.array(dtype=wp.vec3d),
    radius: wp.array(dtype=wp.float64),
    kn: wp.array(dtype=wp.float64),
    ks: wp.array(dtype=wp.float64),
    cand: wp.array2d(dtype=wp.int32),
    count: wp.array(dtype=wp.int32),
    partner: wp.array2d(dtype=wp.int32),
    fs_hist: wp.array2d(dtype=wp.vec3d),
    bond: wp.array2d(dtype=wp.int8),
    L: wp.vec3d,
    periodic: wp.vec3i,
    mat: Material,
    f: wp.array(dtype=wp.vec3d),
    t: wp.array(dtype=wp.vec3d),
    status: wp.array(dtype=wp.int32),
):
    """Sum contact forces and torques on particle i; update its history row."""
    i = wp.tid()
    fi = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    ti = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    nslot = partner.shape[1]
    # 1) existing contacts (touching or bonded, possibly beyond the candidate range)
    for s in range(nslot):
        j = partner[i, s]
        if j >= 0:
            a = wp.min(i, j)
            b = wp.max(i, j)
            p = pair_force(
                x[a],
                x[b],
                v[a],
                v[b],
                w[a],
                w[b],
                radius[a],
                radius[b],
                kn[a],
                kn[b],
                ks[a],
                ks[b],
                fs_hist[i, s],
                wp.int32(bond[i, s]),
                L,
                periodic,
                mat,
            )
            if p.broke != 0 and i == a:
                wp.atomic_add(status, 4 + p.broke, 1)
            if p.active == 0:
                partner[i, s] = -1
                fs_hist[i, s] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
                bond[i, s] = wp.int8(0)
            else:
                fs_hist[i, s] = p.fs
                bond[i, s] = wp.int8(p.bonded)
                F = p.fn + p.fs
                # the normal force acts through both centres: only the shear force twists
                if i == a:
                    fi = fi + F
                    ti = ti + wp.cross(p.ca, p.fs)
                else:
                    fi = fi - F
                    ti = ti - wp.cross(p.cb, p.fs)
    # 2) new contacts among the candidates (rows are id-sorted: deterministic insertion)
    zero = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    for k in range(count[i]):
        j = cand[i, k]
        a = wp.min(i, j)
        b = wp.max(i, j)
        d = min_image(x[b] - x[a], L, periodic)
        if wp.length(d) < radius[a] + radius[b]:
            if find_slot(partner, i, j) < 0:
                s = find_slot(partner, i, -1)
                if s < 0:
                    wp.atomic_max(status, 2, i + 1)
                else:
                    p = pair_force(
                        x[a],
                        x[b],
                        v[a],
                        v[b],
                        w[a],
                        w[b],
                        radius[a],
                        radius[b],
                        kn[a],
                        kn[b],
                        ks[a],
                        ks[b],
                        zero,
                        0,
                        L,
                        periodic,
                        mat,
                    )
                    if p.active != 0:
                        partner[i, s] = j
                        fs_hist[i, s] = p.fs
                        bond[i, s] = wp.int8(0)
                        F = p.fn + p.fs
                        if i == a:
                            fi = fi + F
                            ti = ti + wp.cross(p.ca, p.fs)
                        else:
                            fi = fi - F
                            ti = ti - wp.cross(p.cb, p.fs)
    f[i] = fi
    t[i] = ti


@wp.kernel
def install_bonds(
    x: wp.array(dtype=wp.vec3d),
    radius: wp.array(dtype=wp.float64),
    kind: wp.array(dtype=wp.int8),
    cand: wp.array2d(dtype=wp.int32),
    count: wp.array(dtype=wp.int32),
    partner: wp.array2d(dtype=wp.int32),
    fs_hist: wp.array2d(dtype=wp.vec3d),
    bond: wp.array2d(dtype=wp.int8),
    L: wp.vec3d,
    periodic: wp.vec3i,
    tolerance: wp.float64,
    kind_mask: wp.int32,
    status: wp.array(dtype=wp.int32),
):
    """Bond every candidate pair with centre distance below (1 + tol)(r_i + r_j).

    kind_mask: bit k set = particles of kind k may be bonded (both partners must qualify).
    """
    i = wp.tid()
    if ((kind_mask >> int(kind[i])) & 1) == 0:
        return
    for k in range(count[i]):
        j = cand[i, k]
        if ((kind_mask >> int(kind[j])) & 1) != 0:
            d = min_image(x[j] - x[i], L, periodic)
            if wp.length(d) < (wp.float64(1.0) + tolerance) * (radius[i] + radius[j]):
                s = find_slot(partner, i, j)
                if s < 0:
                    s = find_slot(partner, i, -1)
                    if s < 0:
                        wp.atomic_max(status, 2, i + 1)
                        continue
                    partner[i, s] = j
                    fs_hist[i, s] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
                bond[i, s] = wp.int8(1)


@wp.kernel
def bond_pairs(
    pairs: wp.array2d(dtype=wp.int32),
    partner: wp.array2d(dtype=wp.int32),
    fs_hist: wp.array2d(dtype=wp.vec3d),
    bond: wp.array2d(dtype=wp.int8),
    status: wp.array(dtype=wp.int32),
):
    """Bond listed pairs (one thread per pair writes both mirror rows; rows must differ per pair
    only through distinct particles, so call it with pairs that share no particle, or serially)."""
    p = wp.tid()
    for side in range(2):
        i = pairs[p, side]
        j = pairs[p, 1 - side]
        s = find_slot(partner, i, j)
        if s < 0:
            s = find_slot(partner, i, -1)
            if s < 0:
                wp.atomic_max(status, 2, i + 1)
                continue
            partner[i, s] = j
            fs_hist[i, s] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
        bond[i, s] = wp.int8(1)


@wp.kernel
def contact_observables(
    x: wp.array(dtype=wp.vec3d),
    v: wp.array(dtype=wp.vec3d),
    w: wp.array(dtype=wp.vec3d),
    radius: wp.array(dtype=wp.float64),
    kn: wp.array(dtype=wp.float64),
    ks: wp.array(dtype=wp.float64),
    partner: wp.array2d(dtype=wp.int32),
    fs_hist: wp.array2d(dtype=wp.vec3d),
    bond: wp.array2d(dtype=wp.int8),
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
    for s in range(partner.shape[1]):
        j = partner[i, s]
        if j >= 0:
            d = min_image(x[j] - x[i], L, periodic)
            U = radius[i] + radius[j] - wp.length(d)
            Kn = series(kn[i], kn[j])
            Ks = series(ks[i], ks[j])
            fn = Kn * U
            if U > wp.float64(0.0) or bond[i, s] != 0:
                fsv = fs_hist[i, s]
                fs2 = wp.dot(fsv, fsv)
                if Kn > wp.float64(0.0):
                    e += wp.float64(0.25) * fn * fn / Kn
                if Ks > wp.float64(0.0):
                    e += wp.float64(0.25) * fs2 / Ks
                fm += wp.sqrt(fn * fn + fs2)
                nc += 1
    strain[i] = e
    fsum[i] = fm
    ncontact[i] = nc


@wp.kernel
def export_contacts(
    x: wp.array(dtype=wp.vec3d),
    radius: wp.array(dtype=wp.float64),
    kn: wp.array(dtype=wp.float64),
    partner: wp.array2d(dtype=wp.int32),
    fs_hist: wp.array2d(dtype=wp.vec3d),
    bond: wp.array2d(dtype=wp.int8),
    L: wp.vec3d,
    periodic: wp.vec3i,
    fn_out: wp.array2d(dtype=wp.float64),
    overlap_out: wp.array2d(dtype=wp.float64),
):
    """Signed normal force magnitude (+ compression) [N] and overlap [m] per history slot."""
    i = wp.tid()
    for s in range(partner.shape[1]):
        j = partner[i, s]
        if j >= 0:
            d = min_image(x[j] - x[i], L, periodic)
            U = radius[i] + radius[j] - wp.length(d)
            overlap_out[i, s] = U
            fn_out[i, s] = series(kn[i], kn[j]) * U
