"""Crash-safe file operations: the one atomic write of the project, and the durable append of the ledger.

:func:`write_bytes_atomic` writes ``.<name>.<random>.partial`` beside the target, fsyncs it, renames it onto the
target (``os.replace``, atomic on POSIX) and fsyncs the directory: a reader, or a resume after SIGKILL, sees the old
file or the complete new one, never a torn write. Two processes writing the same target each use their own
temporary, and the last rename wins whole. If anything raises before the rename the temporary is removed; only a
hard kill can leave a ``*.partial`` behind, which a resume sets aside (:mod:`ilcframe.rundir.set_aside`).
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from ilcframe.rundir.crashpoints import crash_point
from ilcframe.rundir.layout import PARTIAL_SUFFIX

_UMASK = os.umask(0)
os.umask(_UMASK)  # read once: mkstemp creates 0600 files, a run's files get the mode open() would give them


def fsync_dir(path: str | os.PathLike) -> None:
    """Make a rename in ``path`` durable; a no-op where directories cannot be opened."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=PARTIAL_SUFFIX)
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        crash_point(f"write:{path.name}")  # tests only: a kill while the file is being written
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)


def write_json_atomic(path: str | os.PathLike, obj: Any) -> None:
    write_bytes_atomic(path, (json.dumps(obj, indent=2, allow_nan=True) + "\n").encode())


def append_line_durable(path: str | os.PathLike, line: str) -> None:
    """Append one line and fsync, so a completed trial's ledger entry survives a crash right after."""
    with open(path, "a", encoding="utf-8") as f:
        f.write(line.rstrip("\n") + "\n")
        f.flush()
        os.fsync(f.fileno())
