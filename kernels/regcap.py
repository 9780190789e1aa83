"""Register cap of the step's heaviest kernels on CUDA (`step_kernel`, WARPGEL_MAX_REGISTERS).

Nsight Compute on the H100 at N = 1e6 (docs/benchmarks.md): pair_forces takes 100 registers
per thread and gather_contacts 94, which caps them at 2 blocks of 256 per multiprocessor
(25 % theoretical occupancy); both run at ~50 % of the DRAM bandwidth, latency-bound. A cap
(CUDA __maxnreg__) trades registers for occupancy, possibly with spills. Unset (the default)
the kernels compile as Warp chooses; WARPGEL_MAX_REGISTERS=<32..255, a multiple of 8> caps
pair_forces, gather_contacts, the fused gathers and the DLVO kernels, for before/after
measurements (`tools/gpu_session.sh rebuild-r64`, ...). Registers change no arithmetic (no
FMA contraction either way), so no result changes; the CPU ignores the cap.
"""

import warp as wp

from .env import multiple

wp.set_module_options({"fuse_fp": False})  # (no kernels here; every kernels/ module says it)

ENV = "WARPGEL_MAX_REGISTERS"


def max_registers() -> int | None:
    """The cap set by WARPGEL_MAX_REGISTERS (None when unset); ValueError when invalid."""
    return multiple(ENV, 8, 32, 255)


def step_kernel(f):
    """wp.kernel, with the register cap when one is set."""
    cap = max_registers()
    return wp.kernel(f) if cap is None else wp.kernel(cuda_max_registers=cap)(f)
