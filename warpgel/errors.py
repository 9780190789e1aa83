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
