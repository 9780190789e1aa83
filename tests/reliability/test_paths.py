"""Output and input path checks (warpgel.io.paths): what is refused and what is allowed."""

from __future__ import annotations

import json
import os

import pytest

import warpgel as wg
from warpgel.errors import InputError
from warpgel.io import hdf5
from warpgel.io.paths import Output, check_outputs, input_file, kind_of, sniff


@pytest.fixture
def files(tmp_path):
    hdf5.write(tmp_path / "run.h5", wg.Structure([[0.5, 0.5, 0.5]], 0.1, wg.Box.cube(1.0)))
    (tmp_path / "r.json").write_text(json.dumps({"a": 1}))
    (tmp_path / "t.csv").write_text("label,z\nx,3\n")
    (tmp_path / "s.xyz").write_text("1\t2\t3\n")
    (tmp_path / "f.png").write_bytes(b"\x89PNG\r\n\x1a\n....")
    (tmp_path / "rec.rrd").write_bytes(b"RRF2\0\0")
    (tmp_path / "blob").write_bytes(b"\0\1\2")
    (tmp_path / "empty").write_bytes(b"")
    (tmp_path / "d").mkdir()
    return tmp_path


def test_sniff_tells_the_kinds_apart(files):
    got = {p.name: sniff(p) for p in sorted(files.iterdir()) if p.is_file()}
    assert got == {
        "blob": "binary",
        "empty": "empty",
        "f.png": "png",
        "r.json": "json",
        "rec.rrd": "rrd",
        "run.h5": "hdf5",
        "s.xyz": "text",
        "t.csv": "csv",
    }


@pytest.mark.parametrize(
    "name, kind, ok",
    [
        ("run.h5", "hdf5", True),  # a run file replaced by a newer one
        ("r.json", "json", True),
        ("t.csv", "csv", True),
        ("empty", "json", True),
        ("rec.rrd", "rrd", True),
        ("f.png", "figure", True),
        ("s.xyz", "text", True),
        ("new.json", "json", True),
        ("run.h5", "json", False),  # issue 13: analyze -o run.h5 destroyed the run file
        ("s.xyz", "json", False),
        ("s.xyz", "csv", False),
        ("s.xyz", "hdf5", False),
        ("r.json", "hdf5", False),
        ("blob", "text", False),
        ("run.h5", "rrd", False),
        ("run.h5", "file", True),  # kind "file": anything may be replaced
    ],
)
def test_existing_files_of_another_kind_are_refused(files, name, kind, ok):
    out = [Output(files / name, "-o", kind)]
    if ok:
        assert check_outputs(out) == [files / name]
    else:
        with pytest.raises(InputError, match="refusing to replace it"):
            check_outputs(out)


def test_an_output_that_is_an_input_is_refused_also_through_links(files):
    (files / "link.h5").symlink_to(files / "run.h5")
    os.link(files / "s.xyz", files / "hard.xyz")
    for out, inp in [
        ("run.h5", "run.h5"),
        ("link.h5", "run.h5"),
        ("hard.xyz", "s.xyz"),
        ("./d/../s.xyz", "s.xyz"),
    ]:
        with pytest.raises(InputError, match="is an input of this command"):
            check_outputs([Output(files / out, "-o", "file")], [files / inp])
    check_outputs([Output(files / "other.h5", "-o", "hdf5")], [files / "run.h5"])


def test_two_outputs_may_not_be_one_file(files):
    with pytest.raises(InputError, match="-o and --table name the same file"):
        check_outputs([Output(files / "x.json", "-o", "json"), Output(files / "x.json", "--table", "csv")])


@pytest.mark.parametrize(
    "path, kind, match",
    [
        ("", "json", "empty path"),
        ("d", "json", "is a folder"),
        ("s.xyz", "dir", "is a file, not a folder"),
        ("s.xyz/x.json", "json", "is a file, not a folder"),
        ("/proc/x.json", "json", "cannot create files in /proc"),
        ("/proc/new/dir", "dir", "cannot create files in /proc"),
        ("x" * 250 + ".json", "json", "file name too long"),
        ("a\0b", "json", "NUL"),
    ],
)
def test_unusable_outputs_are_one_line_errors(files, monkeypatch, path, kind, match):
    monkeypatch.chdir(files)
    with pytest.raises(InputError, match=match) as e:
        check_outputs([Output(path, "-o", kind)])
    assert "\n" not in str(e.value)


def test_a_missing_folder_is_fine_when_its_parent_is_writable(files):
    assert check_outputs([Output(files / "new" / "deeper" / "r.json", "-o", "json")])
    assert check_outputs([Output(files / "new" / "plots", "--plots", "dir")])
    assert not (files / "new").exists()  # checking creates nothing
    assert not [p for p in files.iterdir() if p.name.startswith(".")]  # the probe is gone


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_a_read_only_folder_is_refused(files):
    ro = files / "ro"
    ro.mkdir(mode=0o500)
    with pytest.raises(InputError, match="cannot create files"):
        check_outputs([Output(ro / "r.json", "-o", "json")])


def test_input_files(files):
    assert input_file(files / "s.xyz") == files / "s.xyz"
    with pytest.raises(InputError, match="no such file"):
        input_file(files / "missing.h5")
    with pytest.raises(InputError, match="is a folder, not a config file"):
        input_file(files / "d", "config file")
    with pytest.raises(InputError, match="empty path"):
        input_file("")


def test_kind_of_a_file_name():
    names = ["a.h5", "b.HDF5", "r.json", "s.rrd", "f.png", "f.svg", "t.csv", "s.xyz"]
    assert [kind_of(n) for n in names] == ["hdf5", "hdf5", "json", "rrd", "figure", "figure", "csv", "text"]
