"""The pair table at a neighbour rebuild: free the closed pairs, enter the new candidate pairs.

Open contacts keep their pair id for as long as they stay open (the slot rows refer to
them), so no history ever moves. At a rebuild, after kernels/neighbors.fill_candidates has
written each candidate row as sorted partner ids:

1. `release_pairs` (per pair): every entry that is not an open contact is freed (its history
   is zero), open ones lose their CAND bit;
2. `mark_open` (per particle a): upper candidates (partner > a) that are open contacts of a
   get their pair id (encoded -p - 2) and the CAND bit; need[a] = the others;
3. exclusive scans of need (per particle) and of the free entries (their rank into pb);
4. `allocate_pairs` (per free entry of rank r < total need): the r-th new pair in (a, b)
   order takes this entry (history zero, CAND) and writes its encoded id into row a;
5. `convert_lower` (per particle i): each lower candidate j < i takes the pair id found by
   binary search in the upper part of row j; `decode_upper` then decodes the upper parts.

Every step is a plain kernel with integer arithmetic in a fixed order (no sort, no float
atomics), so the table is the same on any device and the rebuild can sit in a CUDA graph.
Entries that do not fit (more new pairs than free entries) set status[PAIR_OVERFLOW].
"""

import warp as wp

from .contacts import CAND, OPEN
from .scan import BLOCK
from .status import MAX_PAIRS, PAIR_OVERFLOW, raise_max
from .tables import Candidates, ContactRows, candidate

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)

NEED = wp.constant(0)  # slot of totals: new pairs to enter
FREE = wp.constant(1)  # slot of totals: free entries


@wp.kernel
def release_pairs(C: ContactRows):
    """Step 1: free every entry that is not an open contact; clear CAND on the open ones."""
    p = wp.tid()
    if C.pa[p] < 0:
        return
    st = int(C.state[p])
    if (st & OPEN) == 0:
        C.pa[p] = -1
        C.pb[p] = -1
        C.state[p] = wp.int8(0)
        C.fs[p] = wp.vec3d(wp.float64(0.0), wp.float64(0.0), wp.float64(0.0))
    else:
        C.state[p] = wp.int8(st - (st & CAND))


@wp.func
def open_pair(C: ContactRows, a: int, j: int) -> int:
    """The pair id of the open contact (a, j) from a's slot row, -1 if there is none."""
    for s in range(C.fill[a]):
        p = C.slot[a, s]
        if p >= 0:
            if C.pa[p] + C.pb[p] - a == j:
                return p
    return -1


@wp.kernel
def mark_open(N: Candidates, C: ContactRows, need: wp.array(dtype=wp.int32)):
    """Step 2 (thread a; row a holds partner ids)."""
    a = wp.tid()
    b = N.start[a]
    n = int(0)
    for k in range(N.count[a]):
        j = N.items[b + k]
        if j > a:
            p = open_pair(C, a, j)
            if p >= 0:
                N.items[b + k] = -p - 2
                C.state[p] = wp.int8(int(C.state[p]) | CAND)
            else:
                n += 1
    need[a] = n


@wp.kernel
def free_block_counts(C: ContactRows, sums: wp.array(dtype=wp.int32)):
    """sums[b] = free entries in block b of the pair table."""
    b = wp.tid()
    s = int(0)
    for p in range(b * BLOCK, wp.min((b + 1) * BLOCK, C.pa.shape[0])):
        if C.pa[p] < 0:
            s += 1
    sums[b] = s


@wp.kernel
def free_block_ranks(C: ContactRows, sums: wp.array(dtype=wp.int32)):
    """pb[p] of a free entry <- its rank among the free entries."""
    b = wp.tid()
    s = sums[b]
    for p in range(b * BLOCK, wp.min((b + 1) * BLOCK, C.pa.shape[0])):
        if C.pa[p] < 0:
            C.pb[p] = s
            s += 1


@wp.func
def pending(N: Candidates, C: ContactRows, a: int, k: int) -> bool:
    """Entry k of row a (during step 4) is an upper candidate that is not an open contact:
    a partner id above a, or the encoded id of an entry allocated in this step (not OPEN)."""
    e = candidate(N, a, k)
    if e >= 0:
        return e > a
    q = -e - 2
    return (int(C.state[q]) & OPEN) == 0


@wp.kernel
def allocate_pairs(
    N: Candidates,
    C: ContactRows,
    off: wp.array(dtype=wp.int32),
    totals: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    """Step 4 (thread per pair entry)."""
    p = wp.tid()
    n = off.shape[0] - 1
    need = totals[NEED]
    if p == 0:
        free = totals[FREE]
        used = C.pa.shape[0] - free + wp.min(need, free)
        raise_max(status, MAX_PAIRS, used)
        if need > free:
            wp.atomic_max(status, PAIR_OVERFLOW, need - free)
    if C.pa[p] >= 0:
        return
    r = C.pb[p]
    C.pb[p] = -1
    if r >= need:
        return
    lo = int(0)  # off[lo] <= r < off[hi]
    hi = n
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if off[mid] <= r:
            lo = mid
        else:
            hi = mid
    a = lo
    k = r - off[a]
    c = int(0)
    for kk in range(N.count[a]):
        e = candidate(N, a, kk)
        if pending(N, C, a, kk):
            if c == k:
                C.pa[p] = a
                C.pb[p] = e
                C.state[p] = wp.int8(CAND)
                N.items[N.start[a] + kk] = -p - 2
            c += 1


@wp.func
def upper_start(N: Candidates, j: int) -> int:
    """First index of row j holding an encoded pair id (its upper part) during step 5."""
    lo = int(0)
    hi = N.count[j]
    while lo < hi:
        mid = (lo + hi) // 2
        if candidate(N, j, mid) <= -2:
            hi = mid
        else:
            lo = mid + 1
    return lo


@wp.kernel
def convert_lower(N: Candidates, C: ContactRows, upper: wp.array(dtype=wp.int32)):
    """Step 5a (thread i): lower candidates -> pair ids; upper[i] = i's upper start."""
    i = wp.tid()
    base = N.start[i]
    u = int(0)
    while u < N.count[i] and N.items[base + u] >= 0 and N.items[base + u] < i:
        u += 1
    upper[i] = u
    for k in range(u):
        j = N.items[base + k]
        lo = upper_start(N, j)
        hi = N.count[j]
        found = int(-1)
        while lo < hi:
            mid = (lo + hi) // 2
            e = candidate(N, j, mid)
            q = int(-1)
            b = N.count.shape[0]  # above any id: a pending (unallocated) entry sorts last
            if e <= -2:
                q = -e - 2
                b = C.pb[q]
            if b == i:
                found = q
                lo = hi
            elif b < i:
                lo = mid + 1
            else:
                hi = mid
        N.items[base + k] = found


@wp.kernel
def decode_upper(N: Candidates, upper: wp.array(dtype=wp.int32)):
    """Step 5b (thread i): the upper part of row i -> pair ids (-1 where none was allocated)."""
    i = wp.tid()
    base = N.start[i]
    for k in range(upper[i], N.count[i]):
        e = N.items[base + k]
        if e <= -2:
            N.items[base + k] = -e - 2
        else:
            N.items[base + k] = -1
