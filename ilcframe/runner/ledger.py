"""The append-only ledger: one JSON line per finished trial, the commit record of a campaign.

A line is appended (and fsynced) only after the trial's log and the memory after it are on disk, so the last
complete line names the newest trial whose results are safe. A crash can leave a torn last line; :func:`read_ledger`
reports it and :func:`repair_ledger` cuts it off before a resume.

Only the *last* line can be torn by a crash. A damaged line before it (a flipped byte, a line that is not an object
with an integer ``k``, a ``status`` and a ``metrics`` object, or trials out of sequence) is not something a crash
makes: :func:`read_ledger` raises :class:`~ilcframe.errors.RunDirError` naming the line rather than cutting the
ledger there (a resume would then silently rerun, and overwrite, trials that were committed).

Line format::

    {"k": 3, "status": "ok" | "failed" | "diverged", "metrics": {...}, "log": "logs/trial_000003.mcap",
     "log_sha256": "...", "memory": "memory/000003", "wall_s": 0.81, "fault": null}
"""

from __future__ import annotations

import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ilcframe.errors import RunDirError
from ilcframe.runner.atomic import append_line_durable, write_bytes_atomic

log = logging.getLogger(__name__)


@dataclass
class LedgerState:
    entries: list[dict[str, Any]]
    good_bytes: int  # length of the file up to the end of the last complete line
    torn: bool  # a partial last line was found


def read_ledger(path: str | os.PathLike) -> LedgerState:
    path = Path(path)
    if not path.exists():
        return LedgerState([], 0, False)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise RunDirError(f"ledger {path} is unreadable ({e})") from None
    entries: list[dict[str, Any]] = []
    pos, torn, lineno = 0, False, 0
    while pos < len(data):
        end = data.find(b"\n", pos)
        lineno += 1
        last = end < 0 or end + 1 >= len(data)
        if end < 0:
            torn = True
            break
        try:
            entry = json.loads(data[pos:end])
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            if not last:
                raise RunDirError(f"ledger {path} line {lineno} is damaged (not JSON: {e}) and is not the last "
                                  "line, so no crash tore it; restore the file from a backup") from None
            torn = True
            break
        _check_entry(entry, path, lineno, entries[-1]["k"] if entries else 0)
        entries.append(entry)
        pos = end + 1
    if torn:
        log.warning("ledger %s: ignoring a torn line after trial %s", path, entries[-1]["k"] if entries else 0)
    return LedgerState(entries, pos, torn)


def _check_entry(entry: Any, path: Path, lineno: int, previous_k: int) -> None:
    where = f"ledger {path} line {lineno} is damaged"
    if not isinstance(entry, dict):
        raise RunDirError(f"{where}: a JSON {type(entry).__name__}, expected an object")
    k = entry.get("k")
    if isinstance(k, bool) or not isinstance(k, int):
        raise RunDirError(f"{where}: 'k' should be an integer trial number, got {k!r}")
    if k != previous_k + 1:
        raise RunDirError(f"{where}: trial {k} follows trial {previous_k} (trials are committed in sequence)")
    if entry.get("status") not in ("ok", "failed"):
        raise RunDirError(f"{where}: trial {k} has status {entry.get('status')!r}, expected 'ok' or 'failed'")
    metrics = entry.get("metrics")
    if not isinstance(metrics, dict) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in metrics.values()):
        raise RunDirError(f"{where}: trial {k}'s 'metrics' should be an object of numbers, got {metrics!r:.80}")


def repair_ledger(path: str | os.PathLike, state: LedgerState) -> None:
    """Cut a torn last line so the next append starts on a fresh line."""
    if state.torn:
        write_bytes_atomic(path, Path(path).read_bytes()[: state.good_bytes])


def append_entry(path: str | os.PathLike, entry: dict[str, Any]) -> None:
    append_line_durable(path, json.dumps(entry, allow_nan=True))
