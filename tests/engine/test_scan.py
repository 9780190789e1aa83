"""kernels/scan.py: the multi-level exclusive scan against numpy, at every level boundary."""

import numpy as np
import pytest
import warp as wp
from warpgel.kernels import scan


@pytest.mark.parametrize("n", [0, 1, 63, 64, 65, 4095, 4096, 4097, 262_144, 262_145, 300_001])
def test_exclusive_scan_matches_numpy(n, device):
    rng = np.random.default_rng(n)
    v = rng.integers(0, 50, size=n + 1).astype(np.int32)
    v[n] = -7  # overwritten by the total
    values = wp.array(v, dtype=wp.int32, device=device)
    scratch = wp.full(scan.scratch_size(n), -3, dtype=wp.int32, device=device)
    totals = wp.full(3, -5, dtype=wp.int32, device=device)
    scan.exclusive_scan(values, n, scratch, totals, 1, device)
    want = np.concatenate([[0], np.cumsum(v[:n], dtype=np.int64)])
    np.testing.assert_array_equal(values.numpy(), want)
    assert totals.numpy().tolist() == [-5, int(want[-1]), -5]


def test_levels_shrink_to_one_block():
    assert scan.levels(64) == []
    assert scan.levels(65) == [2]
    assert scan.levels(1_000_000) == [15625, 245, 4]
    assert scan.scratch_size(1_000_000) == 15625 + 245 + 4
