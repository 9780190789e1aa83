"""Contacts evaluated once per pair: the pair pass, the per-particle gather, contact bonds.

Storage (kernels.tables.ContactRows): a pair table holds each candidate pair or open contact
once, as the canonical pair (a, b) = (min id, max id) with its history (shear force fs on a,
state bits); each particle's slot row lists the pair ids of its open contacts in the order
they were opened. One step:

1. `pair_forces`, one thread per pair: an open contact is evaluated with its history
   (kernels.contact_law.pair_force) and kept or closed; a closed candidate pair that touches
   opens (NEW, fs from zero history). History and state are written once, by that thread.
2. `gather_contacts`, one thread per particle i: the forces of its open contacts are summed
   in slot order (closed contacts free their slots), then the contacts that opened in step 1
   are claimed in partner-id order (its candidate row) and added. No atomics: every
   particle sums the same terms in the same order as the mirror-row kernel of the previous
   engine, which evaluated every pair twice, so results are bit for bit the same.

On the CPU the two steps run as one ordered loop in one thread (kernels/serial.py: a pair's
evaluation also gives its lower particle's share); `update_open`, `open_candidate` and
`add_new` are the pieces both forms share.

`claim_slot` is the one function that opens a contact or a bond in a slot row (the pair's
existing slot, else the first free one, else the SLOT_OVERFLOW flag). Kernels that open
contacts from both particles' threads (install_bonds, the DLVO bonding) write the same pair
state from both sides (same value, so the order of the two writes does not matter).
"""

import warp as wp

from .contact_law import Load, Material, PairForce, canonical_pair_force, contact_load, pair_force, series
from .regcap import step_kernel
from .space import min_image
from .status import BROKEN_SHEAR, BROKEN_TENSILE, MAX_SLOTS, SLOT_OVERFLOW, raise_max
from .tables import Candidates, ContactRows, Particles, candidate, kn_of

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)

__all__ = ["Load", "Material", "PairForce", "canonical_pair_force", "contact_load", "pair_force", "series"]

# pair state bits (ContactRows.state)
OPEN = wp.constant(1)  # an open contact (touching or bonded): listed in both slot rows
BONDED = wp.constant(2)  # a contact bond
CAND = wp.constant(4)  # a neighbour candidate pair of the last rebuild
NEW = wp.constant(8)  # opened by this step's pair pass (cleared by the next one)
NEW_BOND = wp.constant(16)  # bonded by this step's DLVO term (cleared by the next pair pass)


@wp.func
def has(state: wp.int8, bit: int) -> bool:
    return (int(state) & bit) != 0


@wp.func
def partner(C: ContactRows, p: int, i: int) -> int:
    """The other particle of pair p (i is one of its two)."""
    return C.pa[p] + C.pb[p] - i


@wp.func
def is_bonded(C: ContactRows, p: int) -> bool:
    """Pair p is an open contact with a bond."""
    st = int(C.state[p])
    return (st & OPEN) != 0 and (st & BONDED) != 0


@wp.func
def find_slot(C: ContactRows, i: int, p: int) -> int:
    """The slot of pair p in row i, -1 if it is not there."""
    for s in range(C.fill[i]):
        if C.slot[i, s] == p:
            return s
    return -1


@wp.func
def free_slot(C: ContactRows, i: int) -> int:
    """The first free slot of row i, -1 if the row is full."""
    for s in range(C.fill[i]):
        if C.slot[i, s] < 0:
            return s
    if C.fill[i] < C.slot.shape[1]:
        return C.fill[i]
    return -1


@wp.func
def claim_slot(C: ContactRows, i: int, p: int, status: wp.array(dtype=wp.int32)) -> int:
    """The slot of pair p in row i: its existing slot, else the first free one, else -1 with
    status[SLOT_OVERFLOW] = i + 1.

    Taking a free slot records the row's occupancy in status[MAX_SLOTS] (the table grows from
    it). Row i is written only by thread i (or by one pair thread in bond_pairs). The caller
    sets the pair state (a closed pair's history is zero, so an opened contact starts from
    zero shear force)."""
    s = find_slot(C, i, p)
    if s >= 0:
        return s
    s = free_slot(C, i)
    if s < 0:
        wp.atomic_max(status, SLOT_OVERFLOW, i + 1)
        return -1
    C.slot[i, s] = p
    if s >= C.fill[i]:
        C.fill[i] = s + 1
    used = int(0)
    for k in range(C.fill[i]):
        if C.slot[i, k] >= 0:
            used += 1
    raise_max(status, MAX_SLOTS, used)
    return s


@wp.func
def count_break(status: wp.array(dtype=wp.int32), broke: wp.int32):
    if broke == 1:
        wp.atomic_add(status, BROKEN_TENSILE, 1)
    elif broke == 2:
        wp.atomic_add(status, BROKEN_SHEAR, 1)


@wp.func
def update_open(
    P: Particles,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    mat: Material,
    status: wp.array(dtype=wp.int32),
    p: int,
    st: int,
) -> PairForce:
    """Step 1 for the open contact p (state bits st): its history and state updated, the
    evaluation returned (active 0: the contact closed)."""
    cand = st & CAND
    bonded_old = int(0)
    if (st & BONDED) != 0:
        bonded_old = 1
    f = canonical_pair_force(P, C.pa[p], C.pb[p], C.fs[p], wp.int32(bonded_old), L, periodic, mat)
    count_break(status, f.broke)
    if f.active == 0:
        C.fs[p] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
        C.state[p] = wp.int8(cand)
    else:
        C.fs[p] = f.fs
        bits = cand | OPEN
        if f.bonded != 0:
            bits = bits | BONDED
        C.state[p] = wp.int8(bits)
    return f


@wp.func
def open_candidate(
    P: Particles, C: ContactRows, L: wp.vec3d, periodic: wp.vec3i, mat: Material, p: int, st: int
):
    """Step 1 for the closed candidate pair p (state bits st): opened (NEW) if it touches."""
    a = C.pa[p]
    b = C.pb[p]
    d = min_image(P.x[b] - P.x[a], L, periodic)
    if wp.length(d) < P.radius[a] + P.radius[b]:
        zero = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
        f = canonical_pair_force(P, a, b, zero, 0, L, periodic, mat)
        if f.active != 0:
            C.fs[p] = f.fs
            C.state[p] = wp.int8((st & CAND) | OPEN | NEW)
            C.touched[a] = wp.int8(1)
            C.touched[b] = wp.int8(1)


@step_kernel
def pair_forces(
    P: Particles,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    mat: Material,
    status: wp.array(dtype=wp.int32),
):
    """Step 1 (module docstring), one thread per pair-table entry: update the history of every
    open contact, open the touching candidate pairs."""
    p = wp.tid()
    if C.pa[p] < 0:
        return
    st = int(C.state[p])
    if (st & OPEN) != 0:
        update_open(P, C, L, periodic, mat, status, p, st)
    elif (st & CAND) != 0:
        open_candidate(P, C, L, periodic, mat, p, st)


@wp.func
def add_new(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    status: wp.array(dtype=wp.int32),
    i: int,
    xi: wp.vec3d,
    ri: wp.float64,
    kni: wp.float64,
    q: Load,
) -> Load:
    """Step 2, second part, for particle i (position xi, radius ri, stiffness kni): the
    contacts opened in this step's pair pass claim their slots in partner-id order (its
    candidate row); returns q plus their forces and torques."""
    out = q
    if C.touched[i] != wp.int8(0):
        C.touched[i] = wp.int8(0)
        for k in range(N.count[i]):
            p = candidate(N, i, k)
            if p >= 0:
                if has(C.state[p], NEW):
                    if claim_slot(C, i, p, status) >= 0:
                        c = contact_load(P, i, xi, ri, kni, partner(C, p, i), C.fs[p], L, periodic)
                        out.f = out.f + c.f
                        out.t = out.t + c.t
    return out


@wp.func
def gather_particle(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    status: wp.array(dtype=wp.int32),
    i: int,
) -> Load:
    """Step 2 (module docstring) for particle i: the sum of its contact forces and torques;
    slot row i updated."""
    fi = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    ti = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    xi = P.x[i]
    ri = P.radius[i]
    kni = kn_of(P, i)
    # 1) contacts open before this step, in slot order (closed ones free their slot)
    fill = int(0)
    for s in range(C.fill[i]):
        p = C.slot[i, s]
        if p >= 0:
            st = C.state[p]  # the pair's loads issued together, before the branch on its state
            j = partner(C, p, i)
            fs = C.fs[p]
            if has(st, OPEN):
                q = contact_load(P, i, xi, ri, kni, j, fs, L, periodic)
                fi = fi + q.f
                ti = ti + q.t
                fill = s + 1
            else:
                C.slot[i, s] = -1
    C.fill[i] = fill
    # 2) contacts opened in this step's pair pass, in partner-id order
    out = Load()
    out.f = fi
    out.t = ti
    return add_new(P, N, C, L, periodic, status, i, xi, ri, kni, out)


@step_kernel
def gather_contacts(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    status: wp.array(dtype=wp.int32),
):
    """Step 2 (module docstring): f, t of particle i <- its contacts; slot row i updated."""
    i = wp.tid()
    q = gather_particle(P, N, C, L, periodic, status, i)
    P.f[i] = q.f
    P.t[i] = q.t


@wp.func
def kind_selected(kind_mask: wp.int32, k: wp.int8) -> bool:
    """Bit k of kind_mask is set: particles of kind k take part."""
    return ((kind_mask >> int(k)) & 1) != 0


@wp.kernel
def install_bonds(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    eps: wp.float64,
    kind_mask: wp.int32,
    status: wp.array(dtype=wp.int32),
):
    """Bond every candidate pair with centre distance below (1 + eps)(r_i + r_j).

    kind_mask: bit k set = particles of kind k may be bonded (both partners must qualify).
    Both particles' threads claim their slot and write the same state (OPEN | BONDED added).
    """
    i = wp.tid()
    if not kind_selected(kind_mask, P.kind[i]):
        return
    for k in range(N.count[i]):
        p = candidate(N, i, k)
        if p >= 0:
            j = partner(C, p, i)
            if kind_selected(kind_mask, P.kind[j]):
                d = min_image(P.x[j] - P.x[i], L, periodic)
                if wp.length(d) < (wp.float64(1.0) + eps) * (P.radius[i] + P.radius[j]):
                    if claim_slot(C, i, p, status) >= 0:
                        C.state[p] = wp.int8(int(C.state[p]) | OPEN | BONDED)


@wp.kernel
def bond_pairs(
    pairs: wp.array2d(dtype=wp.int32),
    ids: wp.array(dtype=wp.int32),
    C: ContactRows,
    status: wp.array(dtype=wp.int32),
):
    """Bond listed pairs (ids[q]: the pair id of pairs[q]); one thread per pair writes both
    slot rows, so call it with pairs that share no particle."""
    q = wp.tid()
    p = ids[q]
    for side in range(2):
        claim_slot(C, pairs[q, side], p, status)
    C.state[p] = wp.int8(int(C.state[p]) | OPEN | BONDED)


@wp.kernel
def mirror_rows(
    C: ContactRows,
    partner_out: wp.array2d(dtype=wp.int32),
    fs_out: wp.array2d(dtype=wp.vec3d),
    bond_out: wp.array2d(dtype=wp.int8),
):
    """The (N, slots) mirror-row view of the contacts (the checkpoint layout): partner id
    (-1 free), shear force on the lower-id particle [N], bond flag, in slot order."""
    i = wp.tid()
    for s in range(C.slot.shape[1]):
        p = C.slot[i, s]
        if p >= 0:
            partner_out[i, s] = partner(C, p, i)
            fs_out[i, s] = C.fs[p]
            bond_out[i, s] = wp.int8(0)
            if is_bonded(C, p):
                bond_out[i, s] = wp.int8(1)
        else:
            partner_out[i, s] = -1
            fs_out[i, s] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
            bond_out[i, s] = wp.int8(0)
