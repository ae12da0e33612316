"""Atomic file writes: a temporary file with an unpredictable name in the target folder
(``tempfile.mkstemp``, exclusive, never following a symlink), then ``os.replace``.

The new file gets the mode an ordinary ``open()`` would give it (``0666 & ~umask``;
``mkstemp`` alone gives 0600).  Used by every writer of the package (controller files and
generated code, HJI solution files, reports, figures and animations, the reproduction
cache, sweep CSV exports).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_path", "file_mode", "write_atomic"]


def file_mode() -> int:
    """``0666 & ~umask``: the mode of a new file created by ``open()``."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_path(path: str | Path, *, mkdir: bool = True, suffix: str = ".tmp"
                ) -> Iterator[Path]:
    """A temporary file name in the target folder for writers that need a path (a GIF
    writer, ``savefig`` to a file); moved onto ``path`` when the block succeeds.

    The file is created exclusively (``mkstemp``: unpredictable name, never a symlink), given
    the mode of :func:`file_mode` and ``os.replace``-d onto ``path`` on success; on any error
    it is removed, the target is left as it was and the error propagates.  ``suffix`` lets a
    writer that picks its format from the extension see the right one.
    """
    path = Path(path)
    if mkdir:
        path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        _publish(tmp, path)
    except BaseException:
        if tmp.exists():
            tmp.unlink()
        raise


def write_atomic(path: str | Path, data: str | bytes, *, mkdir: bool = True) -> Path:
    """Write ``data`` (text is UTF-8 encoded) to ``path`` atomically; returns the path.

    ``mkdir`` creates missing parent folders.  On any error the temporary file is removed
    and the target is left as it was; the ``OSError`` propagates.
    """
    path = Path(path)
    if mkdir:
        path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:  # written through the descriptor mkstemp opened: the name is never reopened
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode("utf-8") if isinstance(data, str) else data)
        _publish(Path(tmp), path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _publish(tmp: Path, path: Path) -> None:
    os.chmod(tmp, file_mode())
    os.replace(tmp, path)
