"""TOML input files (configs, pipelines) with one-line errors."""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..errors import FileFormatError, InputError


def read_toml(path, what: str = "config file") -> dict:
    """Parse the TOML file `path`; a missing file is an InputError, bad TOML a FileFormatError."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found") from None
    except tomllib.TOMLDecodeError as e:
        raise FileFormatError(f"{path}: invalid TOML ({e})") from None
