"""Pair search for the structure analysis: count, fill and histogram pairs i < j within a cutoff.

All kernels take a box-commensurate hash grid (warpgel.grid.BoxGrid, scaled coordinates, query
radius of one cell) and filter its candidates by the minimum-image distance. The cutoff of a
pair is `fixed + scale * (r_i + r_j)`: contacts use fixed = 0, scale = 1 + tolerance (or radii
all set to d/2 for a prescribed diameter d); a plain distance cutoff uses scale = 0.
"""

import warp as wp

from .space import min_image, to_grid

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@wp.func
def pair_cutoff(ri: wp.float64, rj: wp.float64, fixed: wp.float64, scale: wp.float64) -> wp.float64:
    return fixed + scale * (ri + rj)


@wp.kernel
def count_pairs(
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3d),
    r: wp.array(dtype=wp.float64),
    L: wp.vec3d,
    periodic: wp.vec3i,
    inv_cell: wp.vec3d,
    fixed: wp.float64,
    scale: wp.float64,
    counts: wp.array(dtype=wp.int32),
):
    """counts[i] = number of j > i with |min_image(x_j - x_i)| <= cutoff(i, j)."""
    i = wp.tid()
    xi = x[i]
    ri = r[i]
    n = int(0)  # noqa: UP018 (Warp needs a typed, mutable loop variable)
    query = wp.hash_grid_query(grid, to_grid(xi, inv_cell), wp.float64(1.0))
    j = int(0)  # noqa: UP018 (Warp needs a typed, mutable loop variable)
    while wp.hash_grid_query_next(query, j):
        if j > i:
            d = min_image(x[j] - xi, L, periodic)
            c = pair_cutoff(ri, r[j], fixed, scale)
            if wp.dot(d, d) <= c * c:
                n += 1
    counts[i] = n


@wp.kernel
def fill_pairs(
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3d),
    r: wp.array(dtype=wp.float64),
    L: wp.vec3d,
    periodic: wp.vec3i,
    inv_cell: wp.vec3d,
    fixed: wp.float64,
    scale: wp.float64,
    offsets: wp.array(dtype=wp.int32),
    pair_j: wp.array(dtype=wp.int32),
    pair_d: wp.array(dtype=wp.vec3d),
):
    """Writes the partners j > i of particle i and min-image vectors x_j - x_i from offsets[i] on.

    The order of partners within a particle's slot range follows the grid; the host sorts them.
    """
    i = wp.tid()
    xi = x[i]
    ri = r[i]
    k = offsets[i]
    query = wp.hash_grid_query(grid, to_grid(xi, inv_cell), wp.float64(1.0))
    j = int(0)  # noqa: UP018 (Warp needs a typed, mutable loop variable)
    while wp.hash_grid_query_next(query, j):
        if j > i:
            d = min_image(x[j] - xi, L, periodic)
            c = pair_cutoff(ri, r[j], fixed, scale)
            if wp.dot(d, d) <= c * c:
                pair_j[k] = j
                pair_d[k] = d
                k += 1


@wp.kernel
def pair_distance_histogram(
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3d),
    L: wp.vec3d,
    periodic: wp.vec3i,
    inv_cell: wp.vec3d,
    r_max: wp.float64,
    dr: wp.float64,
    hist: wp.array(dtype=wp.int32),
):
    """hist[k] += number of pairs i < j with k*dr <= |min_image(x_j - x_i)| < (k+1)*dr < r_max.

    Integer atomics only, so the result is exact and independent of thread order.
    """
    i = wp.tid()
    xi = x[i]
    nb = hist.shape[0]
    query = wp.hash_grid_query(grid, to_grid(xi, inv_cell), wp.float64(1.0))
    j = int(0)  # noqa: UP018 (Warp needs a typed, mutable loop variable)
    while wp.hash_grid_query_next(query, j):
        if j > i:
            d = min_image(x[j] - xi, L, periodic)
            s = wp.length(d)
            if s < r_max:
                b = int(wp.floor(s / dr))
                if b < nb:
                    wp.atomic_add(hist, b, 1)
