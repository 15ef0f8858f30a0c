"""Sweeps and tuning studies: every job of a Hydra multirun is a resumable run dir of its own.

    grid.py         the resumable grid sweeper (``hydra.sweeper.study: null``)
    study.py        the resumable Optuna study sweeper (``experiment=tune_*``)
    launch.py       which jobs still have work, launching just those under their own job numbers
    job.py          one job inside the launcher's process: start its run or continue it, under a lock
    manifest.py     ``sweep.json``: the jobs, their overrides, run dirs and status, the command to re-run
    fingerprint.py  what a finished sweep's configs were built from (a re-run that changed nothing is skipped)
    objective.py    a study's objective read from a finished run (last, min, mean, area)
    storage.py      the study's SQLite storage
    report.py       the job table and ``sweep.png`` at the end of a sweep
    load.py         ``load_sweep``: a sweep dir as tables, for notebooks and ``report=``

``load_sweep`` and ``Sweep`` are importable from here (lazily: the sweepers import this package).
"""

from __future__ import annotations

from typing import Any

__all__ = ["Sweep", "load_sweep"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from ilcframe.runner.sweep import load

        return getattr(load, name)
    raise AttributeError(f"module 'ilcframe.runner.sweep' has no attribute {name!r}")
