"""Pore probes: distance from test points to the nearest particle surface (float64).

For a test point p and particles (x_j, r_j) the signed distance to the nearest surface is
    s(p) = min_j ( |minimum_image(p - x_j)| - r_j )            [m]
(negative inside a particle). The hash-grid pass visits only the 3x3x3 cells around p, so it
sees every particle whose centre lies within `reach` of p (reach = the smallest cell edge);
any particle it missed has s_j >= reach - r_max. A candidate minimum `best <= limit`, with
limit = reach - r_max, is therefore the exact global minimum; otherwise the point is flagged
unresolved and the driver retries it with a coarser grid or the brute-force kernel.
"""

import warp as wp

from .space import min_image, to_grid

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@wp.kernel
def nearest_surface_grid(
    grid: wp.uint64,
    inv_cell: wp.vec3d,
    centres: wp.array(dtype=wp.vec3d),
    radii: wp.array(dtype=wp.float64),
    points: wp.array(dtype=wp.vec3d),
    todo: wp.array(dtype=wp.int32),
    L: wp.vec3d,
    periodic: wp.vec3i,
    limit: wp.float64,
    dist: wp.array(dtype=wp.float64),
    unresolved: wp.array(dtype=wp.int32),
):
    """Hash-grid pass over points[todo[t]]; writes dist and the unresolved flag (1/0)."""
    t = wp.tid()
    i = todo[t]
    p = points[i]
    best = wp.float64(1.0e300)
    query = wp.hash_grid_query(grid, to_grid(p, inv_cell), wp.float64(1.0))
    for j in query:
        s = wp.length(min_image(p - centres[j], L, periodic)) - radii[j]
        best = wp.min(best, s)
    dist[i] = best
    if best <= limit:
        unresolved[i] = 0
    else:
        unresolved[i] = 1


@wp.kernel
def nearest_surface_all(
    centres: wp.array(dtype=wp.vec3d),
    radii: wp.array(dtype=wp.float64),
    points: wp.array(dtype=wp.vec3d),
    todo: wp.array(dtype=wp.int32),
    L: wp.vec3d,
    periodic: wp.vec3i,
    dist: wp.array(dtype=wp.float64),
):
    """Exact brute-force pass over every particle for points[todo[t]]."""
    t = wp.tid()
    i = todo[t]
    p = points[i]
    best = wp.float64(1.0e300)
    for j in range(centres.shape[0]):
        s = wp.length(min_image(p - centres[j], L, periodic)) - radii[j]
        best = wp.min(best, s)
    dist[i] = best
