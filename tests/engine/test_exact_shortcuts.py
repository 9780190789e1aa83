"""Work the kernels skip must not change a bit: `wrap` skips its division inside (0, 0.99 L)
and `finite` replaces wp.isfinite by arithmetic. Both are checked against the plain formulas
(numpy rounds + - * / and floor as the CPU kernels do) on the values where a shortcut could
differ: signed zeros, the edges of the skipped interval, L itself, negatives, inf and NaN."""

import numpy as np
import warp as wp
from warpgel.kernels.integrate import finite
from warpgel.kernels.space import wrap

wp.set_module_options({"fuse_fp": False})  # as the engine compiles (tests/engine/test_rounding.py)


@wp.kernel
def _wrap_all(x: wp.array(dtype=wp.vec3d), L: wp.vec3d, periodic: wp.vec3i, out: wp.array(dtype=wp.vec3d)):
    i = wp.tid()
    out[i] = wrap(x[i], L, periodic)


@wp.kernel
def _finite_all(x: wp.array(dtype=wp.vec3d), out: wp.array(dtype=wp.int32)):
    i = wp.tid()
    out[i] = wp.where(finite(x[i]), 1, 0)


def _edges(L: float) -> np.ndarray:
    c = 0.99 * L
    v = [0.0, -0.0, 5e-324, -5e-324, 1e-300, c, np.nextafter(c, 0), np.nextafter(c, 2 * L)]
    v += [L, np.nextafter(L, 0), np.nextafter(L, 2 * L), 0.5 * L, -0.5 * L, -L, 3.7 * L, -1e-17]
    v += [np.inf, -np.inf, np.nan, 1e308, -1e308]
    return np.array(v, dtype=np.float64)


def test_wrap_is_the_plain_formula_to_the_bit():
    L = np.array([3.1e-6, 1.0, 7.25e-5])
    vals = np.stack([_edges(float(l)) for l in L], axis=1)  # column a: edges of L[a]
    x = wp.array(vals, dtype=wp.vec3d, device="cpu")
    out = wp.empty_like(x)
    wp.launch(_wrap_all, len(vals), inputs=[x, wp.vec3d(*L), wp.vec3i(1, 1, 0), out], device="cpu")
    with np.errstate(invalid="ignore", over="ignore"):
        want = vals - L * np.floor(vals / L)  # the formula without the skip
        want = np.where(want >= L, 0.0, want)
    want[:, 2] = vals[:, 2]  # a closed axis is left alone
    got = out.numpy()
    np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))  # bits, signs of zero


def test_finite_agrees_with_isfinite():
    rng = np.random.default_rng(0)
    edges = _edges(1.0)
    vals = rng.choice(edges, size=(400, 3))
    vals[:50] = rng.choice(edges[np.isfinite(edges)], size=(50, 3))  # all finite, some huge
    x = wp.array(vals, dtype=wp.vec3d, device="cpu")
    out = wp.empty(len(vals), dtype=wp.int32, device="cpu")
    wp.launch(_finite_all, len(vals), inputs=[x, out], device="cpu")
    np.testing.assert_array_equal(out.numpy() == 1, np.isfinite(vals).all(axis=1))
