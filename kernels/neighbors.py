"""Candidate (Verlet) lists from a box-commensurate cell list, sorted by partner id.

A pair (i, j) is a candidate when its surface gap is below `reach` (skin plus any
interaction range beyond contact). Rows are sorted by partner id so that the order of
force summation never depends on when the list was rebuilt.
"""

import warp as wp

from .space import min_image
from .status import CANDIDATE_OVERFLOW, CELL_OCCUPANCY, MAX_CANDIDATES, REBUILDS, raise_max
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


@wp.kernel
def build_candidates(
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
    """Row i of N.rows: partners j (sorted by id) whose gap is below `reach` [m]. The row's
    full count goes to status[MAX_CANDIDATES] (and to CANDIDATE_OVERFLOW when it overflows)."""
    i = wp.tid()
    xi = P.x[i]
    ri = P.radius[i]
    cand = N.rows
    cap = cand.shape[1]
    ci = cell_of(xi, inv_cell, dims, periodic)
    rx = offset_range(dims[0], periodic[0])
    ry = offset_range(dims[1], periodic[1])
    rz = offset_range(dims[2], periodic[2])
    n = int(0)
    for ox in range(rx[0], rx[1] + 1):
        for oy in range(ry[0], ry[1] + 1):
            for oz in range(rz[0], rz[1] + 1):
                c = wp.vec3i(ci[0] + ox, ci[1] + oy, ci[2] + oz)
                inside = int(1)
                for a in range(3):
                    if periodic[a] != 0:
                        c[a] = (c[a] + dims[a]) % dims[a]
                    elif c[a] < 0 or c[a] >= dims[a]:
                        inside = 0
                if inside == 1:
                    fc = flat_cell(c, dims)
                    lo = int(0)
                    if fc > 0:
                        lo = cell_end[fc - 1]
                    for s in range(lo, cell_end[fc]):
                        j = cell_items[s]
                        if j != i:
                            d = min_image(P.x[j] - xi, L, periodic)
                            if wp.length(d) < ri + P.radius[j] + reach:
                                if n < cap:
                                    k = n
                                    while k > 0 and cand[i, k - 1] > j:
                                        cand[i, k] = cand[i, k - 1]
                                        k -= 1
                                    cand[i, k] = j
                                n += 1
    N.count[i] = wp.min(n, cap)
    if n > cap:
        wp.atomic_max(status, CANDIDATE_OVERFLOW, n)
    raise_max(status, MAX_CANDIDATES, n)
    for k in range(n, cap):
        cand[i, k] = -1


@wp.kernel
def sort_rows_by_label(P: Particles, N: Candidates, C: ContactRows):
    """Order row i (pair ids) by the partners' ids (labels) after a spatial re-sort, so every
    sum over candidates runs in the order of an unsorted run (insertion sort; rows are short
    and nearly sorted)."""
    i = wp.tid()
    for k in range(1, N.count[i]):
        p = N.rows[i, k]
        key = int(-1)
        if p >= 0:
            key = label_of(P, C.pa[p] + C.pb[p] - i)
        m = k
        while m > 0:
            q = N.rows[i, m - 1]
            kq = int(-1)
            if q >= 0:
                kq = label_of(P, C.pa[q] + C.pb[q] - i)
            if kq > key:
                N.rows[i, m] = q
                m -= 1
            else:
                break
        N.rows[i, m] = p
