"""The engine's device tables as kernel arguments (@wp.struct of arrays, no copies).

A struct holds references to the arrays of warpgel.engine (ParticleState, ContactTable,
NeighborList); the engine rebuilds a struct whenever it replaces an array (table growth).
"""

import warp as wp

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@wp.struct
class Particles:
    """Per-particle arrays, length N (SI)."""

    x: wp.array(dtype=wp.vec3d)  # position [m], wrapped along periodic axes
    v: wp.array(dtype=wp.vec3d)  # velocity [m/s] (half step)
    w: wp.array(dtype=wp.vec3d)  # spin [rad/s] (half step)
    f: wp.array(dtype=wp.vec3d)  # force of this step [N]
    t: wp.array(dtype=wp.vec3d)  # torque of this step [N m]
    f_ext: wp.array(dtype=wp.vec3d)  # constant external force [N]; one zero while none is set
    radius: wp.array(dtype=wp.float64)  # [m]
    kn: wp.array(dtype=wp.float64)  # particle normal stiffness [N/m]
    ks: wp.array(dtype=wp.float64)  # particle shear stiffness [N/m]
    inv_mass: wp.array(dtype=wp.float64)  # [1/kg] (0: infinite mass)
    inv_inertia: wp.array(dtype=wp.float64)  # [1/(kg m^2)]
    kind: wp.array(dtype=wp.int8)  # 0 structure, 1 void, 2 wall
    motion: wp.array(dtype=wp.int8)  # 0 integrated, 1 prescribed velocity and spin
    label: wp.array(dtype=wp.int32)  # particle id (label) of the particle stored at i
    rank: wp.array(dtype=wp.int32)  # where the particle of id l is stored


@wp.struct
class ContactRows:
    """Contacts: a pair table (history once per pair) and per-particle slot rows of pair ids.

    Pair p (length P): the canonical pair (pa[p], pb[p]) = (min id, max id), -1 = free entry;
    fs[p] the shear force on pa[p] from pb[p] [N], global frame; state[p] the bits of
    kernels/contacts.py (OPEN, BONDED, CAND, NEW, NEW_BOND). Slot s of particle i:
    slot[i, s] = the pair id of one of its open contacts (-1 free), in the order the contacts
    were opened (a contact's forces are summed in this order); every slot from fill[i] on is
    free. touched[i] = 1 when a contact of i opened during this step's pair pass.
    """

    slot: wp.array2d(dtype=wp.int32)  # (N, slots) pair id, -1 = free slot
    fill: wp.array(dtype=wp.int32)  # (N,) slots from fill[i] on are free
    pa: wp.array(dtype=wp.int32)  # (P,) lower particle id, -1 = free pair entry
    pb: wp.array(dtype=wp.int32)  # (P,) higher particle id
    fs: wp.array(dtype=wp.vec3d)  # (P,) shear force on pa from pb [N], global frame
    state: wp.array(dtype=wp.int8)  # (P,) state bits
    touched: wp.array(dtype=wp.int8)  # (N,) a contact of i opened in this step's pair pass


@wp.struct
class Candidates:
    """Neighbour candidates in compact rows (CSR) and the rebuild reference positions.

    Row i is items[start[i] : start[i] + count[i]]: the pair ids (in ContactRows) of i's
    candidates, sorted by partner id (transiently inside a rebuild: the partner ids
    themselves). start is the exclusive prefix sum of count (start[N] = entries in use);
    items has room for more (growth headroom). Read entry k of row i with `candidate`."""

    start: wp.array(dtype=wp.int32)  # (N + 1,) first entry of row i in items
    count: wp.array(dtype=wp.int32)  # (N,) candidates of row i
    items: wp.array(dtype=wp.int32)  # (entries,) pair ids, row after row, each sorted by partner id
    x_ref: wp.array(dtype=wp.vec3d)  # positions at the last rebuild [m]


@wp.func
def candidate(N: Candidates, i: int, k: int) -> int:
    """Entry k (< N.count[i]) of particle i's candidate row: a pair id, -1 if none."""
    return N.items[N.start[i] + k]


@wp.func
def at_kind(a: wp.array(dtype=wp.float64), kind: wp.array(dtype=wp.int8), i: int) -> wp.float64:
    """Particle i's entry of a per-particle float64 array that is either (N,) or a table by
    kind (fewer entries than N: warpgel/engine/state.by_kind, when the values depend on the
    kind alone): kn, ks, inv_mass, inv_inertia."""
    if a.shape[0] == kind.shape[0]:
        return a[i]
    return a[int(kind[i])]


@wp.func
def kn_of(P: Particles, i: int) -> wp.float64:
    """Normal stiffness of particle i [N/m] (at_kind)."""
    return at_kind(P.kn, P.kind, i)


@wp.func
def ks_of(P: Particles, i: int) -> wp.float64:
    """Shear stiffness of particle i [N/m] (at_kind)."""
    return at_kind(P.ks, P.kind, i)


@wp.func
def inv_mass_of(P: Particles, i: int) -> wp.float64:
    """Inverse mass of particle i [1/kg] (at_kind)."""
    return at_kind(P.inv_mass, P.kind, i)


@wp.func
def inv_inertia_of(P: Particles, i: int) -> wp.float64:
    """Inverse moment of inertia of particle i [1/(kg m^2)] (at_kind)."""
    return at_kind(P.inv_inertia, P.kind, i)


@wp.func
def label_of(P: Particles, i: int) -> int:
    """The id (label) of the particle stored at i: i itself until a first spatial re-sort
    (P.label is then one zero: 8 B per particle saved with rank_of)."""
    if P.label.shape[0] == P.x.shape[0]:
        return P.label[i]
    return i


@wp.func
def rank_of(P: Particles, l: int) -> int:
    """Where the particle of id l is stored (l itself until a first re-sort: label_of)."""
    if P.rank.shape[0] == P.x.shape[0]:
        return P.rank[l]
    return l
