"""Periodic-box geometry on the device: wrapping and minimum-image vectors (float64)."""

import warp as wp

wp.set_module_options({"fuse_fp": False})  # no FMA contraction: CUDA rounds as the CPU (docs/engine.md)


@wp.func
def min_image(d: wp.vec3d, L: wp.vec3d, periodic: wp.vec3i) -> wp.vec3d:
    """Minimum-image version of the separation vector d [m] in a box of edges L.

    d - L round(d / L) per periodic axis; below 0.49 L the image shift is zero, so the
    division is skipped there (the result is the same to the bit: d - L * 0 = d)."""
    out = d
    for a in range(3):
        if periodic[a] != 0:
            if wp.abs(d[a]) > wp.float64(0.49) * L[a]:
                out[a] = d[a] - L[a] * wp.round(d[a] / L[a])
    return out


@wp.func
def wrap(x: wp.vec3d, L: wp.vec3d, periodic: wp.vec3i) -> wp.vec3d:
    """Position x wrapped into [0, L) along periodic axes.

    x - L floor(x / L) (0 if that rounds to L); for 0 < x < 0.99 L the floor is 0 and the
    result is x itself, so the division is skipped there (the same bits; x = -0 takes the
    formula, which gives +0)."""
    out = x
    for a in range(3):
        if periodic[a] != 0:
            if not (x[a] > wp.float64(0.0) and x[a] < wp.float64(0.99) * L[a]):
                v = x[a] - L[a] * wp.floor(x[a] / L[a])
                if v >= L[a]:
                    v = wp.float64(0.0)
                out[a] = v
    return out


@wp.func
def to_grid(x: wp.vec3d, inv_cell: wp.vec3d) -> wp.vec3d:
    """Scale a position into hash-grid units (one unit = one cell along each axis)."""
    return wp.vec3d(x[0] * inv_cell[0], x[1] * inv_cell[1], x[2] * inv_cell[2])


@wp.kernel
def scale_points(x: wp.array(dtype=wp.vec3d), inv_cell: wp.vec3d, out: wp.array(dtype=wp.vec3d)):
    i = wp.tid()
    out[i] = to_grid(x[i], inv_cell)
