"""studies/ch8_structures.py: a job paused by its wall limit resumes where it stopped and ends
with the structure of the run that was never paused (the GPU table is made in short calls)."""

import sys
from pathlib import Path

import numpy as np

from warpgel.io import hdf5

sys.path.insert(0, str(Path(__file__).parents[2] / "studies"))
import ch8_structures  # noqa: E402

JOB, N = "vem:16:1", "32"


def _main(out, *extra):
    return ch8_structures.main(["--device", "cpu", "--n", N, "--out", str(out), *extra, JOB])


def test_paused_job_resumes_to_the_uninterrupted_structure(tmp_path):
    whole, split, ck = tmp_path / "whole", tmp_path / "split", tmp_path / "ck"
    assert _main(whole) == 0
    name = "vem_16_s1.h5"
    assert _main(split, "--checkpoint-dir", str(ck), "--wall-limit", "0") == 3
    assert not (split / name).exists() and (ck / "vem_16_s1.ck.h5").exists()
    assert _main(split, "--checkpoint-dir", str(ck)) == 0
    a, b = hdf5.read(whole / name)["structure"], hdf5.read(split / name)["structure"]
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.radii, b.radii) and np.array_equal(a.bonds, b.bonds)
