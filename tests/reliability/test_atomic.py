"""Atomic writes (warpgel.io.atomic): stale temporaries of a killed writer are removed by the
next write of the same output, never a live writer's; finished files honour the umask;
`Outputs` renames all files or none."""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from warpgel.io import atomic
from warpgel.io.atomic import Outputs, atomic_path, remove_stale_temps, temp_pattern

OLD = time.time() - 3 * 3600  # an mtime well before this process started [s]


def _stale(folder: Path, name: str, tag: str = "abcd1234", mtime: float = OLD) -> Path:
    p = folder / f".{name}.{tag}.tmp"
    p.write_text("half a file")
    os.utime(p, (mtime, mtime))
    return p


def test_temp_names_match_the_pattern(tmp_path):
    with atomic_path(tmp_path / "run.h5") as tmp:
        assert temp_pattern("run.h5").fullmatch(tmp.name), tmp.name
        tmp.write_text("x")
    assert not temp_pattern("run.h5").fullmatch("run.h5")
    assert not temp_pattern("run.h5").fullmatch(".run.h5.tmp")
    assert not temp_pattern("run.h5").fullmatch(".run.h5.abcd1234.tmp.bak")


def test_next_write_removes_only_its_own_stale_temporaries(tmp_path):
    mine = _stale(tmp_path, "out.h5")
    other_output = _stale(tmp_path, "other.h5")
    not_ours = tmp_path / ".out.h5.tmp"  # no random part: not a name atomic_path makes
    not_ours.write_text("keep")
    os.utime(not_ours, (OLD, OLD))
    fresh = _stale(tmp_path, "out.h5", "zzzz9999", mtime=time.time() + 5)  # newer than this process
    with atomic_path(tmp_path / "out.h5") as tmp:
        tmp.write_text("new")
    assert (tmp_path / "out.h5").read_text() == "new"
    assert not mine.exists()
    assert other_output.exists() and not_ours.exists() and fresh.exists()


def test_a_live_writer_in_the_folder_keeps_every_temporary(tmp_path):
    """A writer holds a shared flock on the folder while its temporaries exist; the clean-up
    needs the exclusive lock and skips the folder while anyone writes there."""
    stale = _stale(tmp_path, "out.h5")
    fd = os.open(tmp_path, os.O_RDONLY)  # another writer (a separate open file: flock conflicts)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH)
        assert remove_stale_temps(tmp_path / "out.h5") == []
        with atomic_path(tmp_path / "out.h5") as tmp:
            tmp.write_text("new")
        assert stale.exists()
    finally:
        os.close(fd)
    assert remove_stale_temps(tmp_path / "out.h5") == [stale]


def test_sigkill_mid_write_then_a_new_process_cleans_up(tmp_path):
    """A writer killed inside atomic_path leaves its temporary; the next process writing the
    same output removes it (and the output is the new content)."""
    out = tmp_path / "run.json"
    code = textwrap.dedent(
        f"""
        import os, signal, sys
        from warpgel.io.atomic import atomic_path
        with atomic_path({str(out)!r}) as tmp:
            tmp.write_text("half")
            if sys.argv[1] == "kill":
                os.kill(os.getpid(), signal.SIGKILL)
            tmp.write_text("done")
        """
    )
    killed = subprocess.run([sys.executable, "-c", code, "kill"], capture_output=True)
    assert killed.returncode == -signal.SIGKILL
    left = [p for p in tmp_path.iterdir() if temp_pattern("run.json").fullmatch(p.name)]
    assert len(left) == 1 and not out.exists()
    time.sleep(1.1)  # the stale file must be older than the next process (1 s clock margin)
    subprocess.run([sys.executable, "-c", code, "write"], check=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.json"]
    assert out.read_text() == "done"


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_finished_files_honour_the_umask(tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        with atomic_path(tmp_path / "a.json") as tmp:
            tmp.write_text("{}")
        assert atomic.umask() == mask
    finally:
        os.umask(old)
    assert (tmp_path / "a.json").stat().st_mode & 0o777 == mode  # 0666 & ~umask


def test_hdf5_run_files_honour_the_umask(tmp_path):
    import warpgel as wg
    from warpgel.io import hdf5

    old = os.umask(0o022)
    try:
        hdf5.write(tmp_path / "r.h5", wg.Structure([[0.5, 0.5, 0.5]], 0.1, wg.Box.cube(1.0)))
    finally:
        os.umask(old)
    assert (tmp_path / "r.h5").stat().st_mode & 0o777 == 0o644


def test_outputs_rename_all_or_none(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "sub" / "b.csv"
    a.write_text("old")
    with pytest.raises(RuntimeError), Outputs([a, b]) as out:
        out.temp(a).write_text("new a")
        out.temp(b).write_text("new b")
        raise RuntimeError("a later output failed")
    assert a.read_text() == "old" and not b.exists()
    assert [p.name for p in tmp_path.rglob("*") if p.is_file()] == ["a.json"]  # no temporary left
    with Outputs([a, b]) as out:
        out.temp(a).write_text("new a")
        out.temp(b).write_text("new b")
        assert a.read_text() == "old"  # nothing renamed before the end
    assert a.read_text() == "new a" and b.read_text() == "new b"


def test_outputs_clean_stale_temporaries_of_every_announced_target(tmp_path):
    s1, s2 = _stale(tmp_path, "a.json"), _stale(tmp_path, "b.json")
    with Outputs([tmp_path / "a.json", tmp_path / "b.json"]) as out:
        out.temp(tmp_path / "a.json").write_text("a")
        out.temp(tmp_path / "b.json").write_text("b")
    assert not s1.exists() and not s2.exists()
