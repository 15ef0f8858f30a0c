"""The append-only ledger: one JSON line per finished trial, the commit record of a campaign.

A line is appended (and fsynced) only after the trial's log and the memory after it are on disk, so the last
complete line names the newest trial whose results are safe. Line format::

    {"k": 3, "status": "ok" | "failed", "metrics": {...}, "log": "logs/trial_000003.mcap",
     "log_sha256": "...", "memory": "memory/000003", "wall_s": 0.81, "fault": null}

A diverged trial is never committed, so ``status`` is ``ok`` or ``failed`` only (run.json records the divergence).

One reader, two readings:

- **strict** (resume): only the *last* line can be torn by a crash (it has no newline, or does not parse); it is
  reported (``torn``) and :func:`repair_ledger` cuts it off. Any other damaged line (a flipped byte, a line that is
  not an object with an integer ``k``, a ``status`` and a ``metrics`` object of numbers, trials out of sequence)
  is not something a crash makes: :class:`~ilcframe.errors.RunDirError` names the line, rather than cutting the
  ledger there (a resume would then rerun, and overwrite, trials that were committed).
- **tolerant** (reports, notebooks, sweep tables): a damaged line is recorded in ``unreadable`` (``"trial k"``
  or ``"line N"`` -> why) and ``problems``, and skipped; the rest is read.

The reader never logs: callers decide what a problem is worth (a resume warns about a torn line, a sweep table
that reads every job's ledger stays quiet).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ilcframe.errors import RunDirError
from ilcframe.rundir.atomic import append_line_durable, write_bytes_atomic

STATUSES = ("ok", "failed")


@dataclass
class Ledger:
    entries: list[dict[str, Any]]  # the committed trials, in file order
    good_bytes: int  # length of the file up to the end of the last complete line
    torn: bool  # a partial last line was found
    problems: list[str] = field(default_factory=list)
    unreadable: dict[str, str] = field(default_factory=dict)  # tolerant reading only

    @property
    def k_done(self) -> int:
        """The newest committed trial (0 before the first)."""
        return self.entries[-1]["k"] if self.entries else 0


def read_ledger(path: str | os.PathLike, *, tolerant: bool = False) -> Ledger:
    """The ledger at ``path`` (an empty one if the file does not exist yet); see the module docstring."""
    path = Path(path)
    if not path.exists():
        return Ledger([], 0, False)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise RunDirError(f"ledger {path} is unreadable ({e})") from None
    ledger = Ledger([], 0, False)
    pos, lineno = 0, 0
    content_end = len(data.rstrip())  # a line ending at or past this is the last one with content
    while pos < len(data):
        end = data.find(b"\n", pos)
        lineno += 1
        last = end < 0 or end + 1 >= content_end
        raw = data[pos:] if end < 0 else data[pos:end]
        if end < 0 or (last and not _parses(raw)):
            ledger.torn = True
            ledger.problems.append(f"ledger {path}: ignoring a torn last line (line {lineno}) after trial "
                                   f"{ledger.k_done}: a write cut short by a crash")
            break
        try:
            entry = _entry(raw, path, lineno, ledger.k_done, tolerant)
        except RunDirError as e:
            if not tolerant:
                raise
            k = _k_of(raw)
            ledger.unreadable[f"trial {k}" if k is not None else f"line {lineno}"] = str(e)
            ledger.problems.append(str(e))
        else:
            if entry is not None:
                ledger.entries.append(entry)
        pos = end + 1
        ledger.good_bytes = pos
    return ledger


def repair_ledger(path: str | os.PathLike, ledger: Ledger) -> None:
    """Cut a torn last line so the next append starts on a fresh line."""
    if ledger.torn:
        write_bytes_atomic(path, Path(path).read_bytes()[: ledger.good_bytes])


def append_entry(path: str | os.PathLike, entry: dict[str, Any]) -> None:
    append_line_durable(path, json.dumps(entry, allow_nan=True))


def _parses(raw: bytes) -> bool:
    try:
        json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError):
        return False
    return True


def _k_of(raw: bytes) -> int | None:
    try:
        k = json.loads(raw).get("k")
    except (json.JSONDecodeError, UnicodeDecodeError, AttributeError):
        return None
    return k if isinstance(k, int) and not isinstance(k, bool) else None


def _entry(raw: bytes, path: Path, lineno: int, previous_k: int, tolerant: bool) -> dict[str, Any] | None:
    """One line checked (None for a blank line in a tolerant reading); RunDirError naming what is wrong."""
    where = f"ledger {path} line {lineno} is damaged"
    if tolerant and not raw.strip():
        return None
    try:
        entry = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise RunDirError(f"{where} (not JSON: {e}) and is not the last line, so no crash tore it; restore the "
                          "file from a backup") from None
    if not isinstance(entry, dict):
        raise RunDirError(f"{where}: a JSON {type(entry).__name__}, expected an object")
    k = entry.get("k")
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise RunDirError(f"{where}: 'k' should be a trial number (an integer >= 1), got {k!r}")
    if k != previous_k + 1 and not tolerant:
        raise RunDirError(f"{where}: trial {k} follows trial {previous_k} (trials are committed in sequence)")
    if entry.get("status") not in STATUSES:
        raise RunDirError(f"{where}: trial {k} has status {entry.get('status')!r}, expected 'ok' or 'failed'")
    metrics = entry.get("metrics")
    if not isinstance(metrics, dict) or not all(_is_number(v) for v in metrics.values()):
        raise RunDirError(f"{where}: trial {k}'s 'metrics' should be an object of numbers, got {metrics!r:.80}")
    if not (entry.get("wall_s") is None or _is_number(entry["wall_s"])):
        raise RunDirError(f"{where}: trial {k}'s 'wall_s' should be a number, got {entry['wall_s']!r:.40}")
    return entry


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)
