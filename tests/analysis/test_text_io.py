"""Text formats of the thesis software (.x/.y/.z, .xyz, .txyz) and extended XYZ."""

import warnings

import numpy as np
import pytest

import warpgel
from warpgel import io
from warpgel.errors import FileFormatError, InputError
from warpgel.io import text

D = 1.0


@pytest.fixture
def cubic(rng):
    """A jittered simple cubic arrangement of touching particles in a periodic box of 6 d."""
    g = np.stack(np.meshgrid(*[np.arange(6)] * 3, indexing="ij"), -1).reshape(-1, 3).astype(float)
    x = g + 0.5 + rng.normal(0, 1e-3, g.shape)
    return warpgel.Structure(x, 0.5, warpgel.Box(6.0))


def test_xyz_round_trip(tmp_path, cubic):
    p = tmp_path / "s.xyz"
    io.write(p, cubic)
    lines = p.read_text().splitlines()
    assert len(lines) == cubic.n and len(lines[0].split("\t")) == 3
    s = text.read(p, diameter=1.0, box=(6, 6, 6))
    np.testing.assert_array_equal(s.positions, cubic.positions)
    assert np.all(s.radii == 0.5) and s.box.periodic == (True, True, True)


def test_components_round_trip(tmp_path, cubic):
    paths = io.write(tmp_path / "s.x", cubic)
    assert [p.suffix for p in paths] == [".x", ".y", ".z"]
    for suffix in (".x", ".y", ".z"):  # opening any one reads all three
        s = text.read(tmp_path / f"s{suffix}", diameter=1.0, box=(6, 6, 6))
        np.testing.assert_array_equal(s.positions, cubic.positions)


def test_txyz_frames(tmp_path, cubic):
    p = tmp_path / "s.txyz"
    shifted = cubic.positions + 0.1
    text.write_frames(p, [cubic, shifted], stacks=[3, 7])
    first = p.read_text().splitlines()[0].split("\t")
    assert first[0] == "3" and len(first) == 4
    frames = text.read_frames(p, diameter=1.0, box=(6, 6, 6))
    assert [f.attrs["stack"] for f in frames] == [3, 7]
    np.testing.assert_array_equal(frames[0].positions, cubic.positions)
    np.testing.assert_allclose(frames[1].positions, cubic.box.wrap(shifted))
    assert text.read(p, diameter=1.0, box=(6, 6, 6)).attrs["stack"] == 3


def test_extxyz_round_trip(tmp_path, cubic):
    s = warpgel.Structure(
        cubic.positions,
        np.linspace(0.4, 0.5, cubic.n),
        warpgel.Box([6, 6, 6], [True, False, True]),
        kind=None,
    )
    p = tmp_path / "s.extxyz"
    io.write(p, s)
    head = p.read_text().splitlines()[:2]
    assert head[0] == str(s.n)
    assert 'Lattice="6.0 0.0 0.0 0.0 6.0 0.0 0.0 0.0 6.0"' in head[1] and 'pbc="T F T"' in head[1]
    assert "Properties=species:S:1:pos:R:3:radius:R:1" in head[1]
    back = io.read(p)  # carries box, periodicity and radii itself
    np.testing.assert_array_equal(back.positions, s.positions)
    np.testing.assert_array_equal(back.radii, s.radii)
    assert back.box == s.box
    # The same content under .xyz is recognised as extended XYZ.
    q = tmp_path / "s2.xyz"
    q.write_text(p.read_text())
    assert text.read(q).box == s.box


def test_inferred_box_and_diameter_are_announced(tmp_path, cubic):
    p = tmp_path / "s.xyz"
    text.write_xyz(p, cubic.positions - 3.0)
    with pytest.warns(UserWarning) as rec:
        s = text.read(p)
    msgs = " ".join(str(w.message) for w in rec)
    assert "diameter" in msgs and "bounding box" in msgs
    assert np.mean(2 * s.radii) == pytest.approx(1.0, abs=0.01)
    # Bounding box of the spheres: centre span plus one diameter; corner at the origin.
    span = np.ptp(cubic.positions, axis=0) + 2 * s.radii[0]
    np.testing.assert_allclose(s.box.L, span)
    assert s.positions.min() == pytest.approx(s.radii[0])
    np.testing.assert_allclose(s.attrs["origin"], cubic.positions.min(axis=0) - 3.0 - s.radii[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        text.read(p, diameter=1.0, box=(6, 6, 6))  # nothing to announce


def test_closed_box_rejects_outside_particle(tmp_path):
    p = tmp_path / "s.xyz"
    p.write_text("1\t1\t1\n2\t1\t1\n9\t1\t1\n")
    with pytest.raises(InputError, match="outside"):
        text.read(p, diameter=1.0, box=(5, 5, 5), periodic=False)
    s = text.read(p, diameter=1.0, box=(5, 5, 5), periodic=True)
    assert s.positions[2, 0] == pytest.approx(4.0)


@pytest.mark.parametrize(
    "content, line, what",
    [
        ("1\t2\t3\n4\t5\n", 2, "expected 3"),
        ("1\t2\t3\n4\tabc\t6\n", 2, "abc"),
        ("1\t2\t3\n\n4\tnan\t6\n", 3, "finite"),
        ("1\t2\t3\n4\t5\t6\t7\n", 2, "expected 3"),
        ("1\t2\t3\ninf\t5\t6\n", 2, "finite"),
    ],
)
def test_malformed_xyz_names_file_and_line(tmp_path, content, line, what):
    p = tmp_path / "bad.xyz"
    p.write_text(content)
    with pytest.raises(FileFormatError, match=what) as e:
        text.read(p, diameter=1.0, box=(9, 9, 9))
    assert f"bad.xyz:{line}:" in str(e.value)
    assert "\n" not in str(e.value)


def test_malformed_other_files(tmp_path):
    empty = tmp_path / "empty.xyz"
    empty.write_text("\n# only a comment\n")
    with pytest.raises(FileFormatError, match="empty.xyz: no particle"):
        text.read(empty, diameter=1.0, box=(9, 9, 9))
    t = tmp_path / "bad.txyz"
    t.write_text("0\t1\t2\t3\n1.5\t1\t2\t3\n")
    with pytest.raises(FileFormatError, match="not an integer"):
        text.read_frames(t, diameter=1.0, box=(9, 9, 9))
    t.write_text("0\t1\t2\t3\n1\t1\t2\n")
    with pytest.raises(FileFormatError, match="bad.txyz:2:"):
        text.read_frames(t, diameter=1.0)
    (tmp_path / "c.x").write_text("1\n2\n")
    (tmp_path / "c.y").write_text("1\n2\n")
    with pytest.raises(FileFormatError, match="c.z: missing"):
        text.read(tmp_path / "c.x", diameter=1.0)
    (tmp_path / "c.z").write_text("1\n")
    with pytest.raises(FileFormatError, match="different numbers"):
        text.read(tmp_path / "c.y", diameter=1.0)
    e = tmp_path / "e.extxyz"
    e.write_text('3\nLattice="5 0 0 0 5 0 0 0 5" Properties=species:S:1:pos:R:3\nS 1 1 1\nS 2 2 2\n')
    with pytest.raises(FileFormatError, match="e.extxyz:5: file ends"):
        text.read(e, diameter=1.0)
    with pytest.raises(FileFormatError, match="no such file"):
        text.read(tmp_path / "missing.xyz", diameter=1.0)
    with pytest.raises(FileFormatError, match="unknown"):
        text.write(tmp_path / "s.abc", warpgel.Structure(np.ones((2, 3)), 0.5, warpgel.Box(3)))


def test_io_dispatch_reads_text(tmp_path, cubic):
    p = tmp_path / "s.xyz"
    io.write(p, cubic)
    with pytest.warns(UserWarning):
        s = io.read(p)
    assert s.n == cubic.n


LATTICE = 'Lattice="5 0 0 0 5 0 0 0 5"'


@pytest.mark.parametrize(
    "header, body, match",
    [
        (f'{LATTICE} Origin="1 2"', "X 1 1 1\nX 2 2 2\n", "malformed Origin"),
        (f'{LATTICE} Origin="nan 0 0"', "X 1 1 1\nX 2 2 2\n", "Origin holds a non-finite"),
        ('Lattice="5 0 0 0 5 0 0 0"', "X 1 1 1\nX 2 2 2\n", "malformed Lattice"),
        ('Lattice="inf 0 0 0 5 0 0 0 5"', "X 1 1 1\nX 2 2 2\n", "Lattice holds a non-finite"),
        ('Lattice="-5 0 0 0 5 0 0 0 5"', "X 1 1 1\nX 2 2 2\n", "Lattice edges must be positive"),
        (f'{LATTICE} units="d0"', "X 1 1 1\nX 2 2 2\n", "needs d0="),
        (f'{LATTICE} units="d0" d0=-1', "X 1 1 1\nX 2 2 2\n", "d0 must be a positive"),
        (f"{LATTICE} Properties=pos:R:3:kind:I:1", "1 1 1 0\n2 2 2 1e308\n", "kind '1e308' is not 0, 1 or 2"),
        (f"{LATTICE} Properties=pos:R:3:radius:R:-1", "1 1 1\n2 2 2\n", "radius count"),
        (f"{LATTICE} Properties=pos:R:3:radius:R:2", "1 1 1 1 1\n2 2 2 1 1\n", "radius must have 1 value"),
    ],
)
def test_malformed_extxyz_headers(tmp_path, header, body, match):
    p = tmp_path / "h.extxyz"
    p.write_text(f"2\n{header}\n{body}")
    with pytest.raises(FileFormatError, match=match) as e:
        text.read(p)
    assert "h.extxyz:2:" in str(e.value) or "h.extxyz:4:" in str(e.value)


def test_zero_or_negative_particle_counts_are_errors(tmp_path):
    p = tmp_path / "z.extxyz"
    for count in ("0", "-3"):
        p.write_text(f"{count}\n{LATTICE}\n")
        with pytest.raises(FileFormatError, match="z.extxyz:1: the particle count must be at least 1"):
            text.read(p)


def test_bad_radii_and_huge_coordinates_name_the_file(tmp_path):
    p = tmp_path / "r.extxyz"
    p.write_text(f"2\n{LATTICE} Properties=pos:R:3:radius:R:1\n1 1 1 0.5\n2 2 2 -0.5\n")
    with pytest.raises(
        InputError, match=r"r.extxyz: radii must be finite and positive \(particle 1 has -0.5\)"
    ):
        text.read(p)
    q = tmp_path / "far.xyz"
    q.write_text("1.7e308\t0\t0\n-1.7e308\t0\t0\n")
    with pytest.raises(InputError, match="far.xyz: cannot estimate the particle diameter"):
        text.read(q)
    with pytest.raises(InputError, match="far.xyz: coordinates too large for a bounding box"):
        text.read(q, diameter=1.0)
