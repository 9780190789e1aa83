"""TOML input files (configs, pipelines) with one-line errors."""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..errors import FileFormatError, InputError


def read_toml(path, what: str = "config file") -> dict:
    """Parse the TOML file `path`; a missing, unreadable or binary file is an InputError, bad
    TOML a FileFormatError."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a {what}") from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{path}: not a text file (a {what} is TOML text)") from None
    except OSError as e:
        raise InputError(f"{path}: cannot read the {what} ({e.strerror or type(e).__name__})") from None
    except tomllib.TOMLDecodeError as e:
        raise FileFormatError(f"{path}: invalid TOML ({e})") from None
