"""All-or-nothing file writes: a temporary file beside the target, fsync, os.replace, fsync of the folder.

A crash or a kill at any point leaves the old file or the new one, never a torn one; the
checkpoint, the metrics and the exported policy are all written this way.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from typing import IO, Any


def write_atomically(path: str, write: Callable[[IO[Any]], object], mode: str = "w") -> None:
    """`write(file)` into a temporary file beside `path`, fsync it, then os.replace it onto `path`."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".tmp-{os.path.basename(path)}-")
    try:
        with os.fdopen(fd, mode, **({"newline": "", "encoding": "utf-8"} if "b" not in mode else {})) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
    _fsync_dir(folder)


def _fsync_dir(folder: str) -> None:
    """Make a rename in `folder` durable (POSIX; skipped where a directory cannot be opened or fsynced)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


__all__ = ["write_atomically"]
