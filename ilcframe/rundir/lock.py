"""One process at a time in a run dir or a sweep dir: an exclusive, non-blocking lock held while it works.

``<dir>/.lock`` is locked with ``flock(LOCK_EX | LOCK_NB)`` before anything in the dir is read for writing or
written, and holds the holder's pid, host, start time and command line for the message a second process gets. The
kernel drops the lock when its process ends, however it ends, so a lock left by a killed process never blocks a
resume; the file itself stays (removing it would let two processes lock two different files).

A dir on a shared filesystem (a SLURM sweep dir) is covered by the same rule where the filesystem supports locks
across hosts (local disks, NFSv4, NFSv3 with lockd, Lustre and GPFS mounted with locking); where it does not,
taking the lock fails with a :class:`~ilcframe.errors.RunDirError` that says so, rather than running unguarded.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import platform
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ilcframe.errors import RunDirError
from ilcframe.rundir.layout import LOCK


@contextmanager
def exclusive(directory: str | os.PathLike) -> Iterator[Path]:
    """Hold ``directory``'s lock (creating the directory if needed); RunDirError if another process holds it."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / LOCK
    with open(path, "a+", encoding="utf-8") as f:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            raise _in_use(directory, f.read()) from None
        except OSError as e:
            if e.errno in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS):
                raise RunDirError(f"{directory}: this filesystem does not support file locks ({e.strerror}), so "
                                  "ilcframe cannot keep two processes out of one run dir; use a local disk or a "
                                  "filesystem mounted with locking (docs/errors.md)") from None
            raise
        f.seek(0)
        f.truncate()
        f.write(json.dumps({"pid": os.getpid(), "host": platform.node(), "since": time.strftime("%Y-%m-%d %H:%M:%S"),
                            "argv": sys.argv}) + "\n")
        f.flush()
        try:
            yield directory
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def check_free(directory: str | os.PathLike) -> None:
    """RunDirError if another process holds ``directory``'s lock; creates nothing. For a command to refuse before
    anything it calls (Hydra writing its ``.hydra/``) touches the dir; the lock itself is taken by :func:`exclusive`."""
    path = Path(directory) / LOCK
    if not path.is_file():
        return  # a holder creates the file first
    with open(path, encoding="utf-8") as f:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            raise _in_use(directory, f.read()) from None
        except OSError:
            return  # no locks on this filesystem: exclusive() says so
        fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def _in_use(directory: Path | str, holder: str) -> RunDirError:
    return RunDirError(f"{directory} is in use by another process ({_describe(holder)}); wait for it to finish or "
                       "stop it, then run the command again")


def _describe(text: str) -> str:
    try:
        holder = json.loads(text)
        return f"pid {holder['pid']} on {holder['host']}, since {holder['since']}"
    except (ValueError, KeyError, TypeError):
        return "its pid was not recorded"
