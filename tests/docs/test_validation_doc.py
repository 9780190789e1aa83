"""docs/validation.md: every table row is complete and every test it names exists (issue 14)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "validation.md"
COLUMNS = [
    "check",
    "thesis / expected value",
    "thesis' stated uncertainty",
    "our value (machine)",
    "our tolerance",
    "predicted or tuned",
    "command",
]


def _cells(line: str) -> list[str]:
    """Cells of a markdown table row; a backslash-escaped pipe stays inside its cell."""
    parts = re.split(r"(?<!\\)\|", line.strip())
    return [p.strip() for p in parts[1:-1]]


def _tables(text: str) -> list[tuple[list[str], list[list[str]]]]:
    """(header, body rows) of every table in the text."""
    out, lines = [], text.splitlines()
    for i, line in enumerate(lines):
        if i + 1 < len(lines) and line.startswith("|") and re.match(r"^\|( *-+ *\|)+$", lines[i + 1].strip()):
            rows = []
            for body in lines[i + 2 :]:
                if not body.startswith("|"):
                    break
                rows.append(_cells(body))
            out.append((_cells(line), rows))
    return out


def test_every_row_has_its_tables_columns_and_no_empty_cell():
    tables = _tables(DOC.read_text())
    assert len(tables) >= 8
    other = [h for h, _ in tables if h != COLUMNS]
    assert len(other) == 2 and other[0] == other[1]  # Tables 8.2 / 8.3 at N = 8000 and 1000 share a layout
    assert other[0][:3] == ["structure", "a thesis", "a ours"] and "predicted or tuned" in other[0]
    for header, rows in tables:
        assert rows, header
        for row in rows:
            assert len(row) == len(header), row[:1]
            assert all(row), row[:1]  # no empty cell


def test_every_test_path_named_in_a_command_exists():
    named = set()
    for header, rows in _tables(DOC.read_text()):
        if "command" not in header:
            continue
        col = header.index("command")
        for row in rows:
            named |= set(re.findall(r"\btests/[\w/]+(?:\.py)?", row[col]))
    assert named
    missing = sorted(p for p in named if not (ROOT / p).exists())
    assert not missing, missing
