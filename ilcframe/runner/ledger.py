"""The append-only ledger: one JSON line per finished trial, the commit record of a campaign.

A line is appended (and fsynced) only after the trial's log and the memory after it are on disk, so the last
complete line names the newest trial whose results are safe. A crash can leave a torn last line; :func:`read_ledger`
reports it and :func:`repair_ledger` cuts it off before a resume.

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
    data = path.read_bytes()
    entries, pos, torn = [], 0, False
    while pos < len(data):
        end = data.find(b"\n", pos)
        if end < 0:
            torn = True
            break
        try:
            entries.append(json.loads(data[pos:end]))
        except json.JSONDecodeError:
            torn = True
            break
        pos = end + 1
    if torn:
        log.warning("ledger %s: ignoring a torn line after trial %s", path, entries[-1]["k"] if entries else 0)
    return LedgerState(entries, pos, torn)


def repair_ledger(path: str | os.PathLike, state: LedgerState) -> None:
    """Cut a torn last line so the next append starts on a fresh line."""
    if state.torn:
        write_bytes_atomic(path, Path(path).read_bytes()[: state.good_bytes])


def append_entry(path: str | os.PathLike, entry: dict[str, Any]) -> None:
    append_line_durable(path, json.dumps(entry, allow_nan=True))
