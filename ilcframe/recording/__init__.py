"""MCAP trial logs and run loading: ``write_trial``, ``read_trial``, ``load_run``.

A sweep dir loads with ``ilcframe.runner.sweep.load_sweep``.

Imported lazily so that ``import ilcframe.recording`` stays cheap for the trial manager.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "write_trial": "ilcframe.recording.writer",
    "read_trial": "ilcframe.recording.reader",
    "load_run": "ilcframe.recording.run",
    "Run": "ilcframe.recording.run",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'ilcframe.recording' has no attribute {name!r}")
