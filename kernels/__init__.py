"""Warp kernels of warpgel (installed as warpgel.kernels): @wp.kernel/@wp.func only."""
