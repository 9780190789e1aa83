"""warpgel/engine/blocks.py: the per-particle launches' block size (CUDA only; no result depends on it)."""

import pytest

from warpgel.engine import blocks
from warpgel.errors import InputError


def test_block_gives_every_multiprocessor_a_block_within_32_to_256():
    h100 = 132
    assert blocks.block_for(8000, h100) == 32  # 250 blocks, not Warp's 32 of 256 threads
    assert blocks.block_for(12000, h100) == 64  # 188 blocks
    assert blocks.block_for(20000, h100) == 128
    assert blocks.block_for(1_000_000, h100) == 256
    assert blocks.block_for(10, h100) == 32
    for n in (8000, 12000, 20000, 33792, 10**6):
        b = blocks.block_for(n, h100)
        assert b == 32 or n // b >= h100
        assert b == 256 or n < 2 * b * h100


def test_cpu_keeps_warps_default_and_the_override_is_checked(monkeypatch):
    monkeypatch.setenv(blocks.ENV, "256")
    assert blocks.particle_block("cpu", 8000) is None
    assert blocks.fixed_block() == 256
    for bad in ("48", "0", "2048", "x"):
        monkeypatch.setenv(blocks.ENV, bad)
        with pytest.raises(InputError, match="WARPGEL_BLOCK_DIM"):
            blocks.fixed_block()
    monkeypatch.delenv(blocks.ENV)
    assert blocks.fixed_block() is None


@pytest.mark.cuda
def test_block_size_changes_no_result_on_cuda(monkeypatch):
    """The same bonded packing stepped with the automatic block and with 256: bit-identical."""
    import numpy as np

    from .helpers import sheared_bonded

    runs = []
    for env in ("", "256"):
        monkeypatch.setenv(blocks.ENV, env)
        sim, _ = sheared_bonded(8000, "cuda")
        sim.run(300)
        runs.append((sim.positions, sim.velocities))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
