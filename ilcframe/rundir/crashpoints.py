"""Named crash points in the commit sequence of a run dir, for the tests that kill a campaign at each of them.

The trial manager calls :func:`crash_point` at every step of ``start`` and of a trial's commit (see
:mod:`ilcframe.runner.manager`), and :func:`~ilcframe.rundir.atomic.write_bytes_atomic` calls it between writing a
file's temporary and renaming it (``write:<file name>``). Nothing happens unless the environment variable
``ILCFRAME_CRASH_AT`` names the point; it is read by this module only, and only tests set it::

    ILCFRAME_CRASH_AT="trial.memory_saved@3"          SIGKILL at that point of trial 3
    ILCFRAME_CRASH_AT="write:summary.json@2"          while writing summary.json after trial 2
    ILCFRAME_CRASH_AT="start.memory_saved"            during start (which counts as trial 0)
    ILCFRAME_CRASH_AT="write:run.json@0"              while start writes run.json, its commit point
    ILCFRAME_CRASH_AT="trial.ledger_appended@2:stop"  SIGSTOP instead (the process holds its locks, paused)

Several specs may be given, separated by commas. A spec without ``@k`` matches every trial number.
"""

from __future__ import annotations

import os
import signal

ENV = "ILCFRAME_CRASH_AT"

#: the points the trial manager passes, in the order they are met (write:<name> points come from atomic writes)
POINTS = (
    "start.config_saved",       # run_config.yaml written
    "start.memory_saved",       # memory/000000 and memory/last written; run.json (start's commit) not yet
    "trial.log_written",        # trial k's log renamed into logs/
    "trial.memory_saved",       # memory/<k> renamed into place: the ledger line comes next
    "trial.ledger_appended",    # the commit point of trial k passed
    "trial.last_set",           # memory/last names k
    "trial.outputs_written",    # summary.json (and convergence.png) refreshed
)

_current: tuple[str, list[tuple[str, int | None, str]]] | None = None
_trial: int | None = None  # the trial being committed, for the write:<name> points


def set_trial(k: int | None) -> None:
    """The trial whose files are being written now (0 during start)."""
    global _trial
    _trial = k


def _specs() -> list[tuple[str, int | None, str]]:
    global _current
    text = os.environ.get(ENV, "")
    if _current is None or _current[0] != text:
        specs = []
        for item in filter(None, (s.strip() for s in text.split(","))):
            action = "stop" if item.endswith(":stop") else "kill"
            name, _, k = item.removesuffix(":stop").partition("@")
            specs.append((name, int(k) if k else None, action))
        _current = (text, specs)
    return _current[1]


def crash_point(name: str, k: int | None = None) -> None:
    """Kill (or stop) this process here if ``ILCFRAME_CRASH_AT`` names this point (and trial ``k``; default: the
    trial set by :func:`set_trial`)."""
    if ENV not in os.environ:
        return
    k = _trial if k is None else k
    for point, at, action in _specs():
        if point == name and (at is None or at == k):
            os.kill(os.getpid(), signal.SIGSTOP if action == "stop" else signal.SIGKILL)
