"""Atomic file writing: every output is written to a temporary file in its own folder, then
renamed onto its name, so a reader never sees half a file and a failed write keeps the old one.

- Temporary files are named `.NAME.XXXXXXXX.tmp` (`tempfile.mkstemp`, 8 random characters).
- A finished file gets the mode a plain `open()` would give it: 0666 less the umask (mkstemp
  creates 0600).
- A writer killed mid-write (SIGKILL, power loss) leaves its temporary behind. The next
  write of the same output removes those: files of exactly that pattern, last modified
  before this process started, and only while no other writer is active in the folder.
  Every writer holds a shared `flock` on the folder while its temporaries exist; the clean-up
  runs only under an exclusive one, taken without waiting (a folder busy with another
  writer is simply cleaned next time). A lock dies with its process, so a killed writer
  never blocks the clean-up. Where folders cannot be locked (no fcntl, some network file
  systems) only temporaries older than this process by an hour are removed.
- `Outputs` writes several files as one: all to temporaries, renamed together at the end,
  none renamed if anything fails (no partial report set is left behind).
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
import time
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

PREFIX, SUFFIX = ".", ".tmp"
_STARTED = time.time()  # when this module was imported: before any temporary of ours
_UNLOCKED_AGE = 3600.0  # [s] extra age a stale temporary must have where folders cannot be locked


def temp_pattern(name: str) -> re.Pattern:
    """The names `atomic_path` gives the temporaries of an output called `name`."""
    return re.compile(rf"{re.escape(PREFIX + name)}\.[a-z0-9_]{{8}}{re.escape(SUFFIX)}")


def umask() -> int:
    """The process umask (read without changing it where /proc allows)."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class _FolderLock:
    """A flock on a folder: shared while temporaries of ours live in it, exclusive to clean."""

    def __init__(self, folder: Path):
        self.fd = None
        if fcntl is not None:
            with contextlib.suppress(OSError):
                self.fd = os.open(folder, os.O_RDONLY)

    def exclusive(self) -> bool | None:
        """Try the exclusive lock without waiting: True, False (busy) or None (no locks here)."""
        if self.fd is None:
            return None
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            return False
        except OSError:
            return None

    def shared(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self.fd, fcntl.LOCK_SH)

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)  # releases the lock
            self.fd = None


def _clean(folder: Path, names, locked: bool | None) -> list[Path]:
    """Remove stale temporaries of the outputs `names` in `folder` (module docstring)."""
    if locked is False or not names:
        return []
    cutoff = _STARTED - (_UNLOCKED_AGE if locked is None else 1.0)  # 1 s: coarse file clocks
    patterns = [temp_pattern(n) for n in names]
    removed = []
    with contextlib.suppress(OSError), os.scandir(folder) as it:
        for entry in it:
            if not any(p.fullmatch(entry.name) for p in patterns):
                continue
            with contextlib.suppress(OSError):
                if entry.is_file(follow_symlinks=False) and entry.stat().st_mtime < cutoff:
                    os.unlink(entry.path)
                    removed.append(Path(entry.path))
    return removed


def remove_stale_temps(path) -> list[Path]:
    """Remove the temporaries a killed writer of `path` left (module docstring); returns them."""
    path = Path(path)
    lock = _FolderLock(path.parent)
    try:
        return _clean(path.parent, [path.name], lock.exclusive())
    finally:
        lock.release()


class Outputs:
    """Several outputs written as one (module docstring)::

        with Outputs([a, b]) as out:
            write_a(out.temp(a))
            write_b(out.temp(b))
        # both renamed here; on an exception neither is, and no temporary is left

    targets: the outputs to come (optional): the stale temporaries of all of them are
    removed when their folder is first used (later, this writer's own lock forbids it).
    """

    def __init__(self, targets=()):
        self._targets = [Path(p) for p in targets]
        self._temps: list[tuple[Path, Path]] = []
        self._locks: dict[Path, _FolderLock] = {}

    def temp(self, path) -> Path:
        """A new temporary file for `path` (its folder made if needed), renamed onto it at the end."""
        path = Path(path)
        folder = path.parent
        folder.mkdir(parents=True, exist_ok=True)
        key = folder.resolve()
        if key not in self._locks:
            lock = _FolderLock(folder)
            names = {p.name for p in [*self._targets, path] if p.parent.resolve() == key}
            _clean(folder, names, lock.exclusive())
            lock.shared()
            self._locks[key] = lock
        fd, tmp = tempfile.mkstemp(prefix=f"{PREFIX}{path.name}.", suffix=SUFFIX, dir=folder)
        os.close(fd)
        self._temps.append((Path(tmp), path))
        return Path(tmp)

    def commit(self) -> list[Path]:
        """Flush every temporary to disk, give it the umask's mode and rename it onto its path."""
        mode = 0o666 & ~umask()
        for tmp, _ in self._temps:
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
            os.chmod(tmp, mode)
        done = []
        for tmp, path in self._temps:
            os.replace(tmp, path)
            done.append(path)
        self._temps = []
        return done

    def discard(self) -> None:
        for tmp, _ in self._temps:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        self._temps = []

    def close(self) -> None:
        for lock in self._locks.values():
            lock.release()
        self._locks = {}

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                self.commit()
            else:
                self.discard()
        except BaseException:
            self.discard()
            raise
        finally:
            self.close()


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path next to `path`; on success rename it onto `path`.

    On any exception the temporary file is removed and `path` is left untouched, so an
    interrupted write never destroys the previous file.
    """
    with Outputs() as out:
        yield out.temp(path)
