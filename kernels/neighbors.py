"""Candidate (Verlet) lists from a box-commensurate cell list, sorted by partner id.

A pair (i, j) is a candidate when its surface gap is below `reach` (skin plus any
interaction range beyond contact). Rows are sorted by partner id so that the order of
force summation never depends on when the list was rebuilt. The rows are compact (CSR,
kernels.tables.Candidates): a rebuild counts the candidates of every row, testing each pair
once (`count_candidates`: half the cell search), scans the counts into row starts
(kernels/scan.py) and fills each row in id order (`fill_candidates`), searching only the
neighbour cells where the count found a partner. Both passes run the same pair test
(`near`, symmetric to the bit), so they agree. The count pass takes its particles in cell
order (thread t handles particle cell_items[t]): the 32 threads of a CUDA warp then search
the same few cells instead of 32 cells anywhere in the box (ids as a generator leaves them
are spatially random), and on the GPU each particle's nine cell columns go to nine threads.
Counts are integer atomics, so neither changes a row. Measured on an H100 (random bonded
packing, ids permuted): the count pass 8.77 -> 1.97 ms at 1e6, 0.37 -> 0.03 ms at 8 000.
"""

import warp as wp

from .space import min_image
from .status import CANDIDATE_ENTRIES, CANDIDATE_OVERFLOW, CELL_OCCUPANCY, MAX_CANDIDATES, REBUILDS, raise_max
from .tables import Candidates, ContactRows, Particles, label_of

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@wp.kernel
def reset_reference(
    P: Particles,
    N: Candidates,
    flag: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    """Store the rebuild reference (positions), clear the flag, count the rebuild."""
    i = wp.tid()
    N.x_ref[i] = P.x[i]
    if i == 0:
        flag[0] = 0
        status[REBUILDS] = status[REBUILDS] + 1


# -- capturable cell list (the engine's neighbour grid) ----------------------------------------
# A compact cell list (counting sort: count, scan, scatter) built with plain kernels and integer
# atomics, so that a neighbour rebuild can sit inside a captured CUDA graph (wp.HashGrid.build
# sorts with scratch memory that cannot be captured in a conditional graph node). Cells are
# boxes of edge L_a / dims_a; warpgel.grid.CellList holds the arrays.


@wp.func
def cell_of(x: wp.vec3d, inv_cell: wp.vec3d, dims: wp.vec3i, periodic: wp.vec3i) -> wp.vec3i:
    """Integer cell coordinates of position x (periodic axes wrap, closed axes clamp)."""
    c = wp.vec3i(0, 0, 0)
    for a in range(3):
        k = int(wp.floor(x[a] * inv_cell[a]))
        if periodic[a] != 0:
            k = ((k % dims[a]) + dims[a]) % dims[a]
        else:
            k = wp.clamp(k, 0, dims[a] - 1)
        c[a] = k
    return c


@wp.func
def flat_cell(c: wp.vec3i, dims: wp.vec3i) -> int:
    return (c[0] * dims[1] + c[1]) * dims[2] + c[2]


@wp.kernel
def clear_cells(cell_end: wp.array(dtype=wp.int32)):
    cell_end[wp.tid()] = 0


@wp.kernel
def count_cells(
    x: wp.array(dtype=wp.vec3d),
    inv_cell: wp.vec3d,
    dims: wp.vec3i,
    periodic: wp.vec3i,
    cell_end: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    """cell_end[c] += 1 for the cell c of particle i; status[CELL_OCCUPANCY] keeps the highest
    occupancy seen."""
    i = wp.tid()
    c = flat_cell(cell_of(x[i], inv_cell, dims, periodic), dims)
    k = wp.atomic_add(cell_end, c, 1)
    raise_max(status, CELL_OCCUPANCY, k + 1)


@wp.kernel
def scatter_cells(
    x: wp.array(dtype=wp.vec3d),
    inv_cell: wp.vec3d,
    dims: wp.vec3i,
    periodic: wp.vec3i,
    cell_end: wp.array(dtype=wp.int32),
    cell_items: wp.array(dtype=wp.int32),
):
    """After the scan cell_end[c] is the start of cell c: particle i takes the next place of
    its cell, so that afterwards cell_end[c] is the end of cell c (and the start of c + 1)."""
    i = wp.tid()
    c = flat_cell(cell_of(x[i], inv_cell, dims, periodic), dims)
    cell_items[wp.atomic_add(cell_end, c, 1)] = i


@wp.func
def offset_range(dim: int, periodic: int) -> wp.vec2i:
    """Neighbour-cell offsets along one axis, each distinct cell once (small periodic dims)."""
    if periodic != 0 and dim == 1:
        return wp.vec2i(0, 0)
    if periodic != 0 and dim == 2:
        return wp.vec2i(0, 1)
    return wp.vec2i(-1, 1)


@wp.func
def axis_cells(c: int, dim: int, periodic: int) -> wp.vec3i:
    """The distinct cell coordinates next to (and at) coordinate c along one axis: c - 1, c,
    c + 1, wrapped on a periodic axis; -1 where there is none (off a closed axis, or a
    repeat on a periodic axis of 1 or 2 cells: offset_range)."""
    r = offset_range(dim, periodic)
    out = wp.vec3i(-1, -1, -1)
    for k in range(r[1] - r[0] + 1):
        v = c + r[0] + k
        if periodic != 0:
            v = (v + dim) % dim
        elif v < 0 or v >= dim:
            v = -1
        out[k] = v
    return out


@wp.func
def mirrored(k: int, dim: int, periodic: int) -> int:
    """Index in axis_cells of the cell seen back from cell k of axis_cells (offset -o for o)."""
    if offset_range(dim, periodic)[0] == -1:
        return 2 - k
    return k  # offsets 0 (and +1 = -1 on a periodic axis of 2 cells)


@wp.func
def near(
    P: Particles, xi: wp.vec3d, ri: wp.float64, j: int, L: wp.vec3d, periodic: wp.vec3i, reach: wp.float64
) -> bool:
    """Particle j is a candidate of the particle at xi of radius ri: gap below `reach` [m].
    Symmetric to the bit: min_image(-d) = -min_image(d), r_i + r_j = r_j + r_i."""
    d = min_image(P.x[j] - xi, L, periodic)
    return wp.length(d) < ri + P.radius[j] + reach


@wp.func
def cell_start(cell_end: wp.array(dtype=wp.int32), fc: int) -> int:
    """First place of cell fc in the cell list (its end is cell_end[fc])."""
    if fc > 0:
        return cell_end[fc - 1]
    return 0


@wp.kernel
def clear_candidates(N: Candidates):
    """Rebuild pass 0: start and count zero (both accumulate with integer atomics)."""
    i = wp.tid()
    N.count[i] = 0
    N.start[i] = 0


@wp.kernel
def count_candidates(
    cell_end: wp.array(dtype=wp.int32),
    cell_items: wp.array(dtype=wp.int32),
    dims: wp.vec3i,
    inv_cell: wp.vec3d,
    P: Particles,
    N: Candidates,
    L: wp.vec3d,
    periodic: wp.vec3i,
    reach: wp.float64,
    columns: int,
):
    """Rebuild pass 1, each pair once. A particle's 3x3x3 neighbour cells form nine columns
    (a, b) of three cells; each thread takes `columns` of them (9 / columns threads per
    particle: 1 on the GPU, where short threads hide latency; 9 on the CPU, which runs
    threads one by one): thread t handles particle i = cell_items[t / (9 / columns)] (cell
    order: a warp's particles share cells and their loads). It tests the particles of the
    cells of a higher flat index than i's own cell, and those above i in its own cell. For
    each candidate pair (i, j): start[i] and start[j] count it (the scan makes them row
    starts), and bit 9a + 3b + c of count[i] (count[j]) marks the neighbour cell (a, b, c)
    of axis_cells that holds the partner: the cells the fill pass must visit. Integer
    atomics only: the counts do not depend on the split or on thread order."""
    t = wp.tid()
    per = 9 // columns
    i = cell_items[t // per]
    xi = P.x[i]
    ri = P.radius[i]
    ci = cell_of(xi, inv_cell, dims, periodic)
    own = flat_cell(ci, dims)
    xs = axis_cells(ci[0], dims[0], periodic[0])
    ys = axis_cells(ci[1], dims[1], periodic[1])
    zs = axis_cells(ci[2], dims[2], periodic[2])
    n = int(0)
    mask = int(0)
    first = (t % per) * columns
    for col in range(first, first + columns):
        a = col // 3
        b = col % 3
        for c in range(3):
            if xs[a] >= 0 and ys[b] >= 0 and zs[c] >= 0:
                fc = flat_cell(wp.vec3i(xs[a], ys[b], zs[c]), dims)
                if fc >= own:
                    for s in range(cell_start(cell_end, fc), cell_end[fc]):
                        j = cell_items[s]
                        if fc > own or j > i:
                            if near(P, xi, ri, j, L, periodic, reach):
                                n += 1
                                mask = mask | (1 << (9 * a + 3 * b + c))
                                ma = mirrored(a, dims[0], periodic[0])
                                mb = mirrored(b, dims[1], periodic[1])
                                mc = mirrored(c, dims[2], periodic[2])
                                wp.atomic_add(N.start, j, 1)
                                wp.atomic_or(N.count, j, 1 << (9 * ma + 3 * mb + mc))
    if n > 0:
        wp.atomic_add(N.start, i, n)
        wp.atomic_or(N.count, i, mask)


@wp.kernel
def fill_candidates(
    cell_end: wp.array(dtype=wp.int32),
    cell_items: wp.array(dtype=wp.int32),
    dims: wp.vec3i,
    inv_cell: wp.vec3d,
    P: Particles,
    N: Candidates,
    L: wp.vec3d,
    periodic: wp.vec3i,
    reach: wp.float64,
    status: wp.array(dtype=wp.int32),
):
    """Rebuild pass 3 (after the scan of start): row i <- its partners, sorted by id
    (insertion sort), from the cells marked in count[i]; count[i] <- the row's length (the
    fullest row goes to status[MAX_CANDIDATES]). The entries in use go to
    status[CANDIDATE_ENTRIES]; when they do not fit in N.items, every row is left empty and
    status[CANDIDATE_OVERFLOW] = the entries needed (no truncated row). Threads run in id
    order: each writes its own row, and rows lie in id order (in cell order, as the count
    pass runs, the scattered row writes cost more than the shared reads save: 3.24 vs 2.40
    ms at 1e6 on an H100)."""
    i = wp.tid()
    total = N.start[N.count.shape[0]]
    mask = N.count[i]
    N.count[i] = 0
    if i == 0:
        raise_max(status, CANDIDATE_ENTRIES, total)
        if total > N.items.shape[0]:
            wp.atomic_max(status, CANDIDATE_OVERFLOW, total)
    if total > N.items.shape[0]:
        return
    xi = P.x[i]
    ri = P.radius[i]
    ci = cell_of(xi, inv_cell, dims, periodic)
    xs = axis_cells(ci[0], dims[0], periodic[0])
    ys = axis_cells(ci[1], dims[1], periodic[1])
    zs = axis_cells(ci[2], dims[2], periodic[2])
    row = N.items
    base = N.start[i]
    room = N.start[i + 1] - base
    n = int(0)
    for a in range(3):
        for b in range(3):
            for c in range(3):
                if (mask >> (9 * a + 3 * b + c)) & 1 != 0:
                    fc = flat_cell(wp.vec3i(xs[a], ys[b], zs[c]), dims)
                    for s in range(cell_start(cell_end, fc), cell_end[fc]):
                        j = cell_items[s]
                        if j != i and n < room:
                            if near(P, xi, ri, j, L, periodic, reach):
                                k = n
                                while k > 0 and row[base + k - 1] > j:
                                    row[base + k] = row[base + k - 1]
                                    k -= 1
                                row[base + k] = j
                                n += 1
    N.count[i] = n
    raise_max(status, MAX_CANDIDATES, n)


@wp.kernel
def sort_rows_by_label(P: Particles, N: Candidates, C: ContactRows):
    """Order row i (pair ids) by the partners' ids (labels) after a spatial re-sort, so every
    sum over candidates runs in the order of an unsorted run (insertion sort; rows are short
    and nearly sorted)."""
    i = wp.tid()
    row = N.items
    b = N.start[i]
    for k in range(1, N.count[i]):
        p = row[b + k]
        key = int(-1)
        if p >= 0:
            key = label_of(P, C.pa[p] + C.pb[p] - i)
        m = k
        while m > 0:
            q = row[b + m - 1]
            kq = int(-1)
            if q >= 0:
                kq = label_of(P, C.pa[q] + C.pb[q] - i)
            if kq > key:
                row[b + m] = q
                m -= 1
            else:
                break
        row[b + m] = p
