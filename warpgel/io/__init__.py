"""File formats: native HDF5 run files; text formats of the thesis software (appendix A.1)."""

from . import hdf5
from .atomic import atomic_path
from .hdf5 import read_structure


def read(path):
    """Read a Structure from any supported file (HDF5 .h5; text formats where available)."""
    from pathlib import Path

    suffix = Path(path).suffix.lower()
    if suffix in (".h5", ".hdf5"):
        return read_structure(path)
    try:
        from . import text
    except ImportError as e:  # pragma: no cover
        raise NotImplementedError(f"no reader for {suffix}") from e
    return text.read(path)


def write(path, structure, **kw):
    """Write a Structure (HDF5 for .h5; text formats where available)."""
    from pathlib import Path

    suffix = Path(path).suffix.lower()
    if suffix in (".h5", ".hdf5"):
        return hdf5.write(path, structure, **kw)
    from . import text

    return text.write(path, structure, **kw)


__all__ = ["atomic_path", "hdf5", "read", "read_structure", "write"]
