"""The linear contact law (PFC3D style) with Coulomb slip and contact bonds, for one pair.

`pair_force` evaluates the canonical pair (a, b) = (min id, max id): the normal force
kn_pair U along the centre line (U the overlap [m]), the shear force carried from the
stored history into the current contact plane plus ks_pair times the shear displacement
increment, Coulomb slip at mu |Fn|, and the tensile / shear failure of a contact bond.
The pair (series) stiffnesses are kn_pair, ks_pair [N/m]. kernels/contacts.py applies the
result to both particles.
"""

import warp as wp

from .space import min_image
from .tables import Particles, kn_of, ks_of

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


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
    kn_pair = series(kna, knb)
    ks_pair = series(ksa, ksb)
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
    fs = fs + vs * (ks_pair * mat.dt)
    fn_mag = kn_pair * U  # > 0 compression, < 0 tension (bonded only)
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
def canonical_pair_force(
    P: Particles,
    a: int,
    b: int,
    fs_old: wp.vec3d,
    bonded_old: wp.int32,
    L: wp.vec3d,
    periodic: wp.vec3i,
    mat: Material,
) -> PairForce:
    """pair_force of the canonical pair a < b from the particle table."""
    return pair_force(
        P.x[a],
        P.x[b],
        P.v[a],
        P.v[b],
        P.w[a],
        P.w[b],
        P.radius[a],
        P.radius[b],
        kn_of(P, a),
        kn_of(P, b),
        ks_of(P, a),
        ks_of(P, b),
        fs_old,
        bonded_old,
        L,
        periodic,
        mat,
    )


@wp.struct
class Load:
    """Force [N] and torque [N m] of one contact on one of its particles."""

    f: wp.vec3d
    t: wp.vec3d


@wp.func
def contact_load(
    P: Particles,
    i: int,
    xi: wp.vec3d,
    ri: wp.float64,
    kni: wp.float64,
    j: int,
    fs: wp.vec3d,
    L: wp.vec3d,
    periodic: wp.vec3i,
) -> Load:
    """The force and torque on particle i (position xi [m], radius ri [m], normal stiffness
    kni [N/m]) of its open contact with j whose shear force after this step's pair_force is
    fs [N] (the force on the lower-id particle).

    The same expressions as pair_force on the same positions, radii and stiffnesses, so the
    result is bit for bit what pair_force handed out (F = fn + fs on a, -F on b; torque
    ca x fs on a, -(cb x fs) on b). Open contacts only (distance > 0)."""
    out = Load()
    if i < j:
        rb = P.radius[j]
        d = min_image(P.x[j] - xi, L, periodic)
        dist = wp.length(d)
        U = ri + rb - dist
        n = d / dist
        fn_mag = series(kni, kn_of(P, j)) * U
        ca = n * (ri - wp.float64(0.5) * U)
        out.f = -n * fn_mag + fs
        out.t = wp.cross(ca, fs)
    else:
        ra = P.radius[j]
        d = min_image(xi - P.x[j], L, periodic)
        dist = wp.length(d)
        U = ra + ri - dist
        n = d / dist
        fn_mag = series(kn_of(P, j), kni) * U
        cb = -n * (ri - wp.float64(0.5) * U)
        out.f = -(-n * fn_mag + fs)
        out.t = -wp.cross(cb, fs)
    return out
