"""WARPGEL_MAX_REGISTERS (kernels/regcap.py): the cap reaches exactly the step's heavy
kernels, bad values are refused, and a capped run gives the same bits as an uncapped one."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CAPPED = (
    "contacts.pair_forces", "contacts.gather_contacts", "brownian.dlvo_pairs",
    "brownian.dlvo_gather", "brownian.dlvo_gather_bd", "fused.gather_damped", "fused.gather_quickmin",
)  # fmt: skip

SHOW = """
from warpgel.kernels import brownian, contacts, fused, integrate
for name in {names!r} + ("contacts.install_bonds", "integrate.integrate"):
    mod, k = name.split(".")
    print(name, getattr(globals()[mod], k).options.get("cuda_max_registers"))
"""

RUN = """
import hashlib, sys
import numpy as np
sys.path.insert(0, {root!r})
from tests.engine.helpers import benchmark
from warpgel.engine import ContactModel, Simulation
s, _ = benchmark("dem_step").random_packing(1500, {device!r})
sim = Simulation(s, ContactModel(kn=100.0, ks=10.0, friction=0.3, damping=0.1,
                 bond_normal_strength=1e-4, bond_shear_strength=1e-6), device={device!r})
sim.install_bonds(eps=0.01)
sim.velocities = np.random.default_rng(1).standard_normal((s.n, 3)) * 2e-3
sim.run(300)
print(hashlib.sha256(sim.positions.tobytes()).hexdigest(), sim.n_bonds)
"""


def _python(code: str, cap: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "WARPGEL_MAX_REGISTERS"}
    if cap is not None:
        env["WARPGEL_MAX_REGISTERS"] = cap
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=ROOT)


def _caps(cap):
    out = _python(SHOW.format(names=CAPPED), cap)
    assert out.returncode == 0, out.stderr
    return dict(line.split() for line in out.stdout.splitlines())


def test_the_cap_reaches_the_heavy_step_kernels_only():
    capped = _caps("64")
    assert {k: capped[k] for k in CAPPED} == dict.fromkeys(CAPPED, "64")
    assert capped["contacts.install_bonds"] == capped["integrate.integrate"] == "None"
    assert set(_caps(None).values()) == {"None"}


@pytest.mark.parametrize("bad", ["65", "16", "x"])
def test_bad_caps_are_refused_by_name(bad):
    out = _python("import warpgel.kernels.contacts", bad)
    assert out.returncode != 0 and "WARPGEL_MAX_REGISTERS must be a multiple of 8" in out.stderr


def test_a_capped_run_is_bit_identical(device):
    code = RUN.format(root=str(ROOT), device=device)
    plain, capped = _python(code, None), _python(code, "64")
    assert plain.returncode == 0 and capped.returncode == 0, plain.stderr + capped.stderr
    assert plain.stdout.split()[0] == capped.stdout.split()[0]
    assert int(plain.stdout.split()[1]) > 0
