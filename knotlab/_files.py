"""Files written atomically: the one home of knotlab's atomic write.

A reader sees the old file or the new one, never half of one; a failure leaves the target
untouched and no temporary file behind. The report, ``knotlab fit --plot`` and
:mod:`knotlab.io` (CAD files, bytes) write through :func:`atomic_writer`.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

__all__ = ["NEW_FILE_MODE", "atomic_writer", "write_atomic"]

#: Mode of a new file: an ordinary, shareable file (not ``0666 & ~umask``: reading the umask
#: means setting it, a race with other threads; not mkstemp's private 0600).
NEW_FILE_MODE = 0o644


def _cannot(path: Path, exc: OSError) -> OSError:
    reason = exc.strerror or str(exc)
    return OSError(exc.errno, f"cannot write {str(path)!r}: {reason}")


@contextlib.contextmanager
def atomic_writer(path: str | os.PathLike, *, binary: bool = False) -> Iterator[IO]:
    """A file written atomically: checked on entry, in place only on success.

    On entry the target is checked and a temporary file is created beside it (so an
    unwritable place fails at once, before the caller computes anything); the caller writes
    to the yielded file; on a normal exit it is flushed, synced, given the mode of the file it
    replaces (or :data:`NEW_FILE_MODE` for a new one) and renamed over ``path``. If the block
    raises, the temporary file is removed and ``path`` is untouched.

    Parameters
    ----------
    path : str or path-like
        The file to write; missing parent directories are created.
    binary : bool, optional
        Open for bytes instead of UTF-8 text.

    Yields
    ------
    file object
        Open for writing text (or bytes).

    Raises
    ------
    OSError
        ``path`` is a directory, an existing file we may not write, or its directory cannot
        be created or written ("cannot write 'path': reason").
    """
    path = Path(path)
    try:
        if path.is_dir():
            raise IsADirectoryError(21, "it is a directory")
        if path.exists() and not os.access(path, os.W_OK):
            raise PermissionError(13, "the file is not writable")
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise _cannot(path, exc) from None
    try:
        with (os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8")) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        try:
            mode = stat.S_IMODE(os.stat(path).st_mode)
        except FileNotFoundError:
            mode = NEW_FILE_MODE
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_atomic(path: str | os.PathLike, data: str | bytes) -> Path:
    """Write ``data`` (text or bytes) to ``path`` through :func:`atomic_writer`; returns the
    path."""
    with atomic_writer(path, binary=isinstance(data, bytes | bytearray)) as f:
        f.write(data)
    return Path(path)
