"""Contact forces as one ordered loop: the pair pass and the gather in a single thread.

The CPU backend runs a kernel's threads one after the other, so the two passes of
kernels/contacts.py (every pair, then every particle) can be one loop, and the pair
evaluations then serve the gather directly:

1. the closed candidate pairs that touch open (NEW; kernels.contacts.open_candidate), in
   pair-table order, as in the pair pass;
2. for each particle i in storage order, its slot row in slot order: an open contact
   (i, j > i) is evaluated with its history here (kernels.contacts.update_open) and its
   result is i's share (F = fn + fs, torque ca x fs: the expressions contact_load repeats,
   kernels/contact_law.py), so that end costs no second evaluation; a contact (j < i, i)
   was evaluated at j, earlier in the loop, and i's share is contact_load as in the gather;
   closed contacts free their slot; then the contacts opened in 1. claim their slots in
   partner-id order (kernels.contacts.add_new).

Every pair is evaluated once from the state at the start of the step (no pair reads
another pair's result, no evaluation reads f or t), every particle sums the same terms in
the same order as gather_contacts, and the counters are integer atomics, so the result is
the two-pass step's to the bit (tests/engine/test_serial.py). A slot that adds nothing adds
+0 to a sum that started at +0 (the same bits; it keeps the sum outside the branches, which
the CPU compiler would otherwise route through memory). It relies on the slot-row
invariant of kernels/contacts.py: an open contact sits in both particles' slot rows (only a
full row breaks it, which sets SLOT_OVERFLOW: the run stops with CapacityError at the
chunk's check in either form).

The order is the loop's, not a scheduler's: launch it with one thread. On CUDA that would
be one GPU thread for the whole system; there the two-pass kernels run.
"""

import warp as wp

from .contact_law import Load, Material
from .contacts import CAND, OPEN, add_new, contact_load, open_candidate, update_open
from .tables import Candidates, ContactRows, Particles, kn_of

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@wp.func
def serial_particle(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    mat: Material,
    status: wp.array(dtype=wp.int32),
    i: int,
):
    """Step 2 of the module docstring for particle i: f[i], t[i] and slot row i."""
    zero = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    fi = zero
    ti = zero
    xi = P.x[i]
    ri = P.radius[i]
    kni = kn_of(P, i)
    fill = int(0)
    for s in range(C.fill[i]):
        p = C.slot[i, s]
        qf = zero
        qt = zero
        if p >= 0:
            st = int(C.state[p])
            if (st & OPEN) == 0:
                C.slot[i, s] = -1
            else:
                a = C.pa[p]
                if a == i:  # the lower end: this is the pair's one evaluation
                    f = update_open(P, C, L, periodic, mat, status, p, st)
                    if f.active == 0:
                        C.slot[i, s] = -1
                    else:
                        qf = f.fn + f.fs
                        qt = wp.cross(f.ca, f.fs)
                        fill = s + 1
                else:
                    q = contact_load(P, i, xi, ri, kni, a, C.fs[p], L, periodic)
                    qf = q.f
                    qt = q.t
                    fill = s + 1
        fi = fi + qf
        ti = ti + qt
    C.fill[i] = fill
    out = Load()
    out.f = fi
    out.t = ti
    out = add_new(P, N, C, L, periodic, status, i, xi, ri, kni, out)
    P.f[i] = out.f
    P.t[i] = out.t


@wp.kernel
def serial_contacts(
    P: Particles,
    N: Candidates,
    C: ContactRows,
    L: wp.vec3d,
    periodic: wp.vec3i,
    mat: Material,
    status: wp.array(dtype=wp.int32),
):
    """kernels.contacts.pair_forces, then gather_contacts, as one loop (module docstring);
    launch with one thread."""
    for p in range(C.pa.shape[0]):
        st = int(C.state[p])
        if (st & (OPEN | CAND)) == CAND and C.pa[p] >= 0:
            open_candidate(P, C, L, periodic, mat, p, st)
    for i in range(P.x.shape[0]):
        serial_particle(P, N, C, L, periodic, mat, status, i)
