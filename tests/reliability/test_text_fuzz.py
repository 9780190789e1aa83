"""Random and mutated text structure files through the analyze loader: a malformed file is an
InputError / FileFormatError naming it, never another exception (issue 13).

Valid files of every text format (.xyz, extended XYZ, .x/.y/.z, .txyz) are mutated token by
token and line by line (numbers replaced by junk, NaN, inf, huge or negative values; lines
dropped, doubled, cut; header keys Lattice, Origin, pbc, Properties, units, d0 rewritten),
and random text is tried too. 200 examples per format in `make test`, 2 000 in the slow suite.
"""

from __future__ import annotations

import argparse
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from warpgel.commands.analyze import _load
from warpgel.errors import FileFormatError, InputError

D = 5e-7  # particle diameter [m]
FAST = settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck), database=None)
SLOW = settings(max_examples=2000, deadline=None, suppress_health_check=list(HealthCheck), database=None)

_JUNK = ["nan", "inf", "-inf", "1e400", "-1e400", "-1", "0", "1e-320", "x", "", "1,5", "0x10", '"', "=", "T"]
_JUNK += ["9" * 30, "-0", "1e308", "5e-7", "2.5e-6", "3", "-3", "Lattice=", 'Origin="1 2"', "pbc=T"]
_HEADER = [
    'Lattice="{L} 0 0 0 {L} 0 0 0 {L}"',
    'Lattice="{L} 0 0 0 {L} 0 0 0"',
    'Lattice="{L} 1 0 0 {L} 0 0 0 {L}"',
    'Lattice="0 0 0 0 0 0 0 0 0"',
    'Lattice="inf 0 0 0 inf 0 0 0 inf"',
    'Lattice="-{L} 0 0 0 {L} 0 0 0 {L}"',
    'Lattice="nan 0 0 0 1 0 0 0 1"',
    'Lattice="a b c d e f g h i"',
    'Origin="0 0 0"',
    'Origin="1 2"',
    'Origin="nan 0 0"',
    'Origin="inf 0 0"',
    'Origin="1e300 1e300 1e300"',
    'Origin="x y z"',
    'pbc="T T T"',
    'pbc="F F F"',
    'pbc="T F"',
    'pbc="yes"',
    "Properties=species:S:1:pos:R:3",
    "Properties=species:S:1:pos:R:3:radius:R:1:kind:I:1:kind_name:S:1",
    "Properties=pos:R:3:radius:R:1",
    "Properties=pos:R:2",
    "Properties=pos:R:-3",
    "Properties=pos:R:3:radius:R:0",
    "Properties=pos:R:3:kind:I:1",
    "Properties=pos:R:3:radius:R:1:radius:R:1",
    "Properties=species:S:1:pos:R:x",
    "Properties=pos:R:3:radius:R:-1",
    "Properties=",
    "Properties=pos:R:99999999999999999999",
    'units="d0" d0=5e-7',
    'units="d0" d0=0',
    'units="d0" d0=-1',
    'units="d0" d0=inf',
    'units="d0"',
    'units="m"',
]


def _lattice(n_side=3) -> np.ndarray:
    g = np.stack(np.meshgrid(*[np.arange(n_side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    return (g + 0.5) * D


def _valid(fmt: str) -> dict[str, str]:
    """A small valid file of each format: {suffix: content}."""
    x = _lattice().tolist()  # Python floats: repr() gives plain numbers
    L = 3 * D
    if fmt == "xyz":
        return {".xyz": "".join("\t".join(repr(v) for v in row) + "\n" for row in x)}
    if fmt == "components":
        return {s: "".join(f"{row[a]!r}\n" for row in x) for a, s in enumerate((".x", ".y", ".z"))}
    if fmt == "txyz":
        rows = [f"{k}\t" + "\t".join(repr(v) for v in row) for k in (0, 2) for row in x]
        return {".txyz": "\n".join(rows) + "\n"}
    props = "species:S:1:pos:R:3:radius:R:1:kind:I:1:kind_name:S:1"
    head = f'{len(x)}\nLattice="{L} 0 0 0 {L} 0 0 0 {L}" Origin="0 0 0" pbc="T T T" Properties={props}\n'
    body = "".join("X " + " ".join(repr(v) for v in row) + f" {D / 2!r} 0 structure\n" for row in x)
    return {".extxyz" if fmt == "extxyz" else ".xyz": head + body}


@st.composite
def _mutated(draw, fmt: str) -> dict[str, str]:
    files = _valid(fmt)
    out = {}
    for suffix, content in files.items():
        lines = content.splitlines()
        for _ in range(draw(st.integers(0, 4))):
            if not lines:
                break
            k = draw(st.integers(0, len(lines) - 1))
            op = draw(st.sampled_from(["token", "token", "drop", "double", "cut", "insert", "header"]))
            toks = lines[k].split()
            if op == "token" and toks:
                toks[draw(st.integers(0, len(toks) - 1))] = draw(st.sampled_from(_JUNK) | st.text(max_size=6))
                lines[k] = " ".join(toks)
            elif op == "drop":
                del lines[k]
            elif op == "double":
                lines.insert(k, lines[k])
            elif op == "cut":
                lines[k] = lines[k][: draw(st.integers(0, max(0, len(lines[k]) - 1)))]
            elif op == "insert":
                lines.insert(k, draw(st.sampled_from(_JUNK) | st.text(max_size=20)))
            elif op == "header" and fmt == "extxyz" and len(lines) > 1:
                keys = draw(st.lists(st.sampled_from(_HEADER), min_size=0, max_size=4))
                lines[1] = " ".join(keys).format(L=3 * D)
        if draw(st.booleans()) and fmt == "extxyz" and lines:  # a wrong particle count
            lines[0] = draw(st.sampled_from(["0", "-1", "1", "26", "28", "1000000000000", "abc"]))
        out[suffix] = "\n".join(lines) + ("\n" if draw(st.booleans()) else "")
    return out


def _random_text() -> st.SearchStrategy:
    numbers = st.floats(allow_nan=True, allow_infinity=True).map(repr)
    token = numbers | st.sampled_from(_JUNK) | st.text(alphabet='0123456789.-+eE \t"=TFLatice', max_size=8)
    line = st.lists(token, max_size=6).map(" ".join)
    return st.lists(line, max_size=12).map("\n".join) | st.text(max_size=200)


_ARGS = st.builds(
    argparse.Namespace,
    diameter=st.sampled_from([None, D, D / 2]),
    box=st.sampled_from([None, [3 * D] * 3, [1e-9] * 3, [10 * D, 3 * D, 3 * D]]),
    periodic=st.sampled_from([None, True, False]),
)


def _through_loader(files: dict[str, str], args) -> None:
    """Write `files` and load them as `warpgel analyze` does: only warpgel errors may come out."""
    with tempfile.TemporaryDirectory() as d:
        for suffix, content in files.items():
            (Path(d) / f"s{suffix}").write_text(content)
        first = Path(d) / f"s{next(iter(files))}"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                frames = _load(first, args)
            except (InputError, FileFormatError) as e:
                assert "\n" not in str(e) and str(e), repr(e)
                return
        for s in frames:  # what loaded is a valid structure
            assert s.n > 0 and np.all(np.isfinite(s.positions)) and np.all(s.radii > 0)


FORMATS = ["xyz", "extxyz", "extxyz_as_xyz", "components", "txyz"]


def _fmt(name: str) -> str:
    return "extxyz" if name.startswith("extxyz") else name


@pytest.mark.parametrize("fmt", FORMATS)
@FAST
@given(data=st.data(), args=_ARGS)
def test_mutated_files_fail_cleanly(fmt, data, args):
    files = data.draw(_mutated(_fmt(fmt)))
    if fmt == "extxyz_as_xyz":  # extended XYZ content in a .xyz file (recognised by its count line)
        files = {".xyz": next(iter(files.values()))}
    _through_loader(files, args)


@pytest.mark.parametrize("suffix", [".xyz", ".extxyz", ".x", ".txyz"])
@FAST
@given(content=_random_text(), args=_ARGS)
def test_random_text_fails_cleanly(suffix, content, args):
    files = {suffix: content} if suffix != ".x" else {s: content for s in (".x", ".y", ".z")}
    _through_loader(files, args)


@pytest.mark.slow
@pytest.mark.parametrize("fmt", FORMATS)
@SLOW
@given(data=st.data(), args=_ARGS)
def test_mutated_files_fail_cleanly_many(fmt, data, args):
    files = data.draw(_mutated(_fmt(fmt)))
    if fmt == "extxyz_as_xyz":
        files = {".xyz": next(iter(files.values()))}
    _through_loader(files, args)


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".xyz", ".extxyz", ".x", ".txyz"])
@SLOW
@given(content=_random_text(), args=_ARGS)
def test_random_text_fails_cleanly_many(suffix, content, args):
    files = {suffix: content} if suffix != ".x" else {s: content for s in (".x", ".y", ".z")}
    _through_loader(files, args)


def test_the_valid_files_load():
    """The files the mutations start from are valid (so the mutations test the parser)."""
    args = argparse.Namespace(diameter=None, box=None, periodic=None)
    for fmt in ("xyz", "extxyz", "components", "txyz"):
        with tempfile.TemporaryDirectory() as d:
            files = _valid(fmt)
            for suffix, content in files.items():
                (Path(d) / f"s{suffix}").write_text(content)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                frames = _load(Path(d) / f"s{next(iter(files))}", args)
            assert frames[0].n == 27, fmt  # 3 x 3 x 3 lattice
