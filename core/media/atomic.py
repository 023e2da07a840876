"""Atomic file writes: write to a temporary file in the same folder, fsync, rename.

A reader (or a crash) never sees a half-written file: either the old content or the new. The
file gets normal permissions (a replaced file keeps its own), not the 0600 of a temporary file.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import IO, Iterator

__all__ = ["atomic_open", "atomic_write_bytes", "atomic_write_text", "FILE_MODE"]

_UMASK = os.umask(0o022)  # read once (setting it is process-wide, so never again)
os.umask(_UMASK)
#: what a new file gets: the user's normal permissions (0o666 less the umask), not the 0600 of
#: a temporary file
FILE_MODE = 0o666 & ~_UMASK


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", encoding: str | None = "utf-8") -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success it replaces ``path`` atomically.

    Parameters
    ----------
    path : destination file.
    mode : ``"w"`` (text) or ``"wb"`` (binary).
    encoding : text encoding, ignored for binary mode.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open supports 'w' and 'wb', not {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        kwargs = {} if "b" in mode else {"encoding": encoding, "newline": ""}
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        try:  # a replaced file keeps its mode; a new one gets the user's normal permissions
            mode = path.stat().st_mode & 0o7777
        except FileNotFoundError:
            mode = FILE_MODE
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)


def atomic_write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically (newlines written as given)."""
    with atomic_open(path, "w", encoding=encoding) as fh:
        fh.write(text)
