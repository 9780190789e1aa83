"""Bit-identical final positions and bonds of small fixed-seed CPU runs (VEM, BD, bonded DEM,
a pipeline), recorded on main before the architecture redesign (golden.json)."""

import json

import pytest

from .cases import CASES, GOLDEN, run_case


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_run_is_bit_identical(name, tmp_path):
    expected = json.loads(GOLDEN.read_text())[name]
    assert run_case(name, tmp_path) == expected


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_run_is_bit_identical_with_device_loops(name, tmp_path, monkeypatch):
    """The same runs with every relaxation and every multi-chunk run as a device loop
    (warpgel/engine/loops.py; on the CPU the flag is read on the host)."""
    monkeypatch.setenv("WARPGEL_DEVICE_LOOPS", "1")
    expected = json.loads(GOLDEN.read_text())[name]
    assert run_case(name, tmp_path) == expected
