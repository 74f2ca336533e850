"""Atomic file writes: a reader sees the old file or the new one, never a partial one.

Every file the project writes (figures, run folders, checkpoints, tuned configs) goes through here:
a temporary file next to the target, flushed and fsynced, then ``os.replace``d onto it; on an error
the temporary file is removed.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import tempfile
from collections.abc import Iterator
from typing import Any

_UMASK = os.umask(0)
os.umask(_UMASK)


def _tmp_next_to(path: pathlib.Path, suffix: str):
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix, dir=path.parent)
    os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the file the usual permissions
    return fd, tmp


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "wb") -> Iterator[Any]:
    """Open a temporary file next to ``path`` for writing; replace ``path`` with it on success."""
    path = pathlib.Path(path)
    fd, tmp = _tmp_next_to(path, ".tmp")
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[str]:
    """A temporary file *name* next to ``path`` with the same suffix (for writers that open the
    file themselves: matplotlib, SB3's ``save``, video writers); replaced onto ``path`` on success."""
    path = pathlib.Path(path)
    fd, tmp = _tmp_next_to(path, path.suffix)
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
