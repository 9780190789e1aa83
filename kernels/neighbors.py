"""Candidate (Verlet) lists from a box-commensurate hash grid, sorted by partner id.

A pair (i, j) is a candidate when its surface gap is below `reach` (skin plus any
interaction range beyond contact). Rows are sorted by partner id so that the order of
force summation never depends on when the list was rebuilt.
"""

import warp as wp

from .space import min_image, to_grid


@wp.kernel
def build_candidates(
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3d),
    radius: wp.array(dtype=wp.float64),
    L: wp.vec3d,
    periodic: wp.vec3i,
    inv_cell: wp.vec3d,
    reach: wp.float64,
    cand: wp.array2d(dtype=wp.int32),
    count: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    """Fill row i of `cand` with partners j whose gap is below `reach` [m]; flag overflow."""
    i = wp.tid()
    xi = x[i]
    ri = radius[i]
    cap = cand.shape[1]
    n = int(0)
    query = wp.hash_grid_query(grid, to_grid(xi, inv_cell), wp.float64(1.0))
    for j in query:
        if j != i:
            d = min_image(x[j] - xi, L, periodic)
            if wp.length(d) < ri + radius[j] + reach:
                if n < cap:
                    # insertion into the id-sorted row
                    k = n
                    while k > 0 and cand[i, k - 1] > j:
                        cand[i, k] = cand[i, k - 1]
                        k -= 1
                    cand[i, k] = j
                n += 1
    count[i] = wp.min(n, cap)
    if n > cap:
        wp.atomic_max(status, 1, n)
    for k in range(n, cap):
        cand[i, k] = -1


@wp.kernel
def reset_reference(
    x: wp.array(dtype=wp.vec3d),
    radius: wp.array(dtype=wp.float64),
    x_ref: wp.array(dtype=wp.vec3d),
    r_ref: wp.array(dtype=wp.float64),
    flag: wp.array(dtype=wp.int32),
    status: wp.array(dtype=wp.int32),
):
    i = wp.tid()
    x_ref[i] = x[i]
    r_ref[i] = radius[i]
    if i == 0:
        flag[0] = 0
        status[7] = status[7] + 1
