"""All-or-nothing file writes: a temporary file beside the target, fsync, os.replace, fsync of the folder.

A crash or a kill at any point leaves the old file or the new one, never a torn one; the
checkpoint, the metrics, the config and the exported policy are all written this way. A
failed write (a full disk, a read-only folder) raises OSError naming the target and leaves
the old file as it was.

Fault injection for the reliability tests: `NEST_MJX_CRASH_AT=POINT:N[:ERRNO]` makes the
N-th pass of this process through `fault_point(POINT)` exit at once with status 137 (as
`kill -9` would leave it), or, with an errno name such as ENOSPC, raise that OSError there.
The writer passes `<stem>-write` (`checkpoint-write`, `policy-write`, ...) after the temporary
file is written and fsynced and before the rename; train.py passes `epoch` with an epoch in flight.
"""

from __future__ import annotations

import errno
import os
import tempfile
from collections import Counter
from collections.abc import Callable
from typing import IO, Any

CRASH_ENV = "NEST_MJX_CRASH_AT"
_TMP_PREFIX = ".tmp-"
_hits: Counter[str] = Counter()  # passes through each fault point in this process


def fault_point(name: str) -> None:
    """Count a pass through `name`; exit(137) or raise the named OSError on the pass NEST_MJX_CRASH_AT picks."""
    spec = os.environ.get(CRASH_ENV)
    if not spec:
        return
    point, count, *action = spec.split(":")
    if point != name:
        return
    _hits[name] += 1
    if _hits[name] != int(count):
        return
    if not action:
        os._exit(137)
    code = getattr(errno, action[0])
    raise OSError(code, os.strerror(code))


def write_atomically(path: str, write: Callable[[IO[Any]], object], mode: str = "w") -> None:
    """`write(file)` into a temporary file beside `path`, fsync it, then os.replace it onto `path`.

    OSError (a full disk, an unwritable folder) is raised again naming `path`; the temporary file is removed.
    """
    folder = os.path.dirname(os.path.abspath(path))
    name = os.path.basename(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f"{_TMP_PREFIX}{name}-")
    except OSError as err:
        raise OSError(err.errno, err.strerror, path) from err
    try:
        with os.fdopen(fd, mode, **({"newline": "", "encoding": "utf-8"} if "b" not in mode else {})) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        fault_point(f"{os.path.splitext(name)[0]}-write")
        os.replace(tmp, path)
    except BaseException as err:
        os.unlink(tmp)
        if isinstance(err, OSError):
            raise OSError(err.errno, err.strerror, path) from err
        raise
    _fsync_dir(folder)


def prepare_folder(folder: str) -> None:
    """Create `folder` if needed, remove the temporary files that killed writes left there, and prove it writable.

    A run folder belongs to one writer at a time, so every temporary file in it is a dead one
    (a checkpoint's can be as large as the replay buffer). OSError naming the folder if it cannot be written.
    """
    try:
        os.makedirs(folder, exist_ok=True)
        for name in os.listdir(folder):
            if name.startswith(_TMP_PREFIX):
                os.unlink(os.path.join(folder, name))
        with tempfile.TemporaryFile(dir=folder, prefix=_TMP_PREFIX):
            pass
    except OSError as err:
        raise OSError(err.errno, err.strerror, folder) from err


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


__all__ = ["CRASH_ENV", "fault_point", "prepare_folder", "write_atomically"]
