"""Every kernel module compiles without FMA contraction (fuse_fp = False), so CUDA rounds an
expression as Warp's CPU backend does wherever it is inlined (docs/engine.md, "Rounding on
CUDA and CPU"). A new kernel module without the option would make the fused / unfused and
re-sorted / plain GPU runs differ again; this test names it."""

import importlib
import pkgutil

import warp as wp
import warpgel.kernels as kernels


def test_every_kernel_module_disables_fma_contraction():
    names = [m.name for m in pkgutil.iter_modules(kernels.__path__)]
    assert len(names) >= 10
    missing = []
    for name in names:
        mod = importlib.import_module(f"warpgel.kernels.{name}")
        if wp.get_module_options(mod)["fuse_fp"] is not False:
            missing.append(name)
    assert missing == [], f"kernel modules without fuse_fp=False: {missing}"
