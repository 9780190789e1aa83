"""What `warpgel` prints when something goes wrong (cli.main): one readable line per error or
warning, Warp's CUDA driver warning only where CUDA was asked for, tracebacks only for bugs."""

from __future__ import annotations

import subprocess
import sys
import warnings

import pytest

from warpgel import pipeline as pl
from warpgel.cli import main, one_line
from warpgel.errors import plain

from .inputs import lattice


def _cuda() -> bool:
    import warp as wp

    from warpgel.device import init

    init()
    return wp.is_cuda_available()


def test_no_cuda_warning_unless_cuda_is_asked_for(tmp_path):
    """Warp prints "Could not find or load the NVIDIA CUDA driver" from native code at start-up
    on a machine without a driver; only a CUDA request that fails may mention it."""
    from warpgel.io import hdf5

    hdf5.write(tmp_path / "in.h5", lattice())
    for argv in (
        ["info"],
        ["analyze", "in.h5", "--methods", "coordination", "--device", "cpu", "-o", "r.json"],
    ):
        p = subprocess.run(
            [sys.executable, "-m", "warpgel", *argv], capture_output=True, text=True, cwd=tmp_path
        )
        assert p.returncode == 0, p.stderr
        assert "CUDA" not in p.stderr and "Warp" not in p.stderr, p.stderr
    if not _cuda():
        p = subprocess.run(
            [sys.executable, "-m", "warpgel", "analyze", "in.h5", "--device", "cuda", "-o", "r2.json"],
            capture_output=True,
            text=True,
            cwd=tmp_path,
        )
        lines = p.stderr.strip().splitlines()
        assert p.returncode == 2 and len(lines) == 1, p.stderr
        assert "no CUDA device is available" in lines[0]


def test_generate_without_a_generator_says_why(capsys):
    assert main(["generate"]) == 2
    out = capsys.readouterr()
    assert "vem" in out.out  # the help of `generate`
    assert out.err.strip() == "warpgel generate: error: choose one of vem, bd"


def test_python_warnings_are_one_readable_line_each(tmp_path, capfd):
    """`warpgel run` used to print raw UserWarning lines with their source."""

    @pl.stage("test_warn")
    def noisy(ctx, params, output):
        for _ in range(3):
            warnings.warn("the thing\nis odd", UserWarning, stacklevel=1)
        warnings.warn("another", RuntimeWarning, stacklevel=1)
        return pl.StageOutput(None, None, {})

    try:
        (tmp_path / "p.toml").write_text('[pipeline]\ndevice = "cpu"\n[[stage]]\ntype = "test_warn"\n')
        assert main(["run", str(tmp_path / "p.toml"), "--no-progress"]) == 0
    finally:
        pl.STAGES.pop("test_warn", None)
    err = capfd.readouterr().err.splitlines()
    assert err == ["warpgel: warning: the thing is odd", "warpgel: warning: another"]


def test_a_bug_keeps_its_traceback_and_says_so(monkeypatch, capsys):
    import warpgel.commands.info as info

    def broken(args):
        raise TypeError("an internal bug")

    monkeypatch.setattr(info, "run", broken)
    assert main(["info"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "TypeError: an internal bug" in err
    assert err.strip().splitlines()[-1].startswith("warpgel: internal error")


def test_file_system_refusals_are_one_line(monkeypatch, capsys):
    import warpgel.commands.info as info

    def full(args):
        raise OSError(28, "No space left on device", "/data/run.h5")

    monkeypatch.setattr(info, "run", full)
    assert main(["info"]) == 2
    assert capsys.readouterr().err == "warpgel: error: /data/run.h5: No space left on device\n"


@pytest.mark.parametrize(
    "raw, shown",
    [
        (
            "radii must be positive (particle 3 has np.float64(-1.0))",
            "radii must be positive (particle 3 has -1.0)",
        ),
        ("got np.int64(7) and np.float32(2.5)", "got 7 and 2.5"),
        (
            'x.h5: not a checkpoint ("Unable to synchronously open object '
            "(object 'run_state' doesn't exist)\")",
            "x.h5: not a checkpoint (no 'run_state' in the file)",
        ),
        ("Unable to synchronously open file (file signature not found)", "not an HDF5 file"),
        ("two\nlines", "two lines"),
    ],
)
def test_messages_show_numbers_and_plain_words(raw, shown):
    assert one_line(raw) == shown
    assert plain("x: np.float64(1e-07)") == "x: 1e-07"  # the translation without the line join
