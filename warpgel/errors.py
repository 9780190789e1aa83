"""Exceptions of warpgel. Every one carries a one-line, plain reason."""


class WarpgelError(Exception):
    """Base class of all warpgel errors."""


class InputError(WarpgelError, ValueError):
    """Bad input: impossible parameters, NaN values, particles outside a closed box..."""


class CapacityError(WarpgelError, RuntimeError):
    """A fixed-capacity device table (neighbour or contact slots) overflowed."""


class DivergenceError(WarpgelError, RuntimeError):
    """A run produced non-finite values or exploded; the last good checkpoint is kept."""


class FileFormatError(WarpgelError, ValueError):
    """A file is malformed, truncated or of an unknown format."""


class RunPaused(WarpgelError):
    """A run reached its wall-time limit and wrote a checkpoint to resume from."""

    def __init__(self, message: str, checkpoint=None):
        super().__init__(message)
        self.checkpoint = checkpoint


def plain(text: str) -> str:
    """A message with raw library text translated: h5py's "Unable to synchronously open object
    (object 'x' doesn't exist)" -> "no 'x' in the file", numpy scalars shown as numbers
    (np.float64(-1.0) -> -1.0)."""
    import re

    text = re.sub(r"\bnp\.(?:float|int|uint|complex|bool_?|str_)\d*\(([^()]*)\)", r"\1", str(text))

    def h5(m: re.Match) -> str:
        detail = m.group(1)
        for pattern, repl in (
            (r"object '([^']*)' doesn't exist", r"no '\1' in the file"),
            (r"can't locate attribute:? '?([^']*)'?", r"no attribute '\1'"),
            (r"file signature not found", "not an HDF5 file"),
            (r"unable to open file.*errno = \d+, error message = '([^']*)'.*", r"\1"),
            (r"unable to lock file.*", "the file is locked by another program"),
            (r"truncated file.*", "the file is truncated"),
        ):
            if re.search(pattern, detail):
                return re.sub(rf".*?{pattern}", repl, detail, count=1)
        return detail

    text = re.sub(r"\"?Unable to (?:synchronously )?\w+ \w+ \((.*?)\)\"?(?=\)|$|[;,:. ])", h5, text)
    return text
