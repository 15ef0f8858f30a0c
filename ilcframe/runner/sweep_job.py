"""One job of a sweep, run inside the launcher's process: start its run, or continue the run already in its dir.

A re-launched job (the sweep re-run with the same ``hydra.sweep.dir``, or ``resume=<sweep_dir>``) finds its run dir:

- no run.json: a new run (:meth:`TrialManager.start`);
- a run whose saved experiment equals this job's config, resumable keys aside (``campaign.n_trials`` ...): the run
  is continued from its ledger (:meth:`TrialManager.open`) — a killed job resumes, a finished one is extended when
  ``campaign.n_trials`` was raised, and is left as it is otherwise;
- a run of another experiment: refused, naming the changed keys (as single-run resume does).

The job holds an exclusive lock (``<sweep_dir>/.<job>.lock``, flock) while it works, so a job still running from a
killed driver (an orphaned worker) and its re-launch never write the same run dir at once: the second waits.
The outcome goes back to the sweeper as a small dict (status, code, message); the run dir stays the truth.
"""

from __future__ import annotations

import fcntl
import logging
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from ilcframe.errors import DivergenceError, IlcError, ResumeMismatchError
from ilcframe.runner import rundir
from ilcframe.runner.manager import TrialManager

log = logging.getLogger(__name__)

#: exit codes of the single-run CLI, reused for a job's outcome
CODES = {"done": 0, "converged": 0, "diverged": 1, "failed": 2, "stopped": 3}


def identity_changes(saved: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """``key: old -> new`` for every key outside the resumable ones that differs between two resolved configs."""
    old_id, new_id = rundir.experiment_identity(saved), rundir.experiment_identity(new)
    keys = sorted(k for k in set(old_id) | set(new_id) if old_id.get(k, "<absent>") != new_id.get(k, "<absent>"))
    return [f"{k}: {old_id.get(k, '<absent>')!r} -> {new_id.get(k, '<absent>')!r}" for k in keys]


@contextmanager
def job_lock(run_dir: Path) -> Iterator[None]:
    """Exclusive lock of one job's run dir, held beside it (never inside: a failed start leaves no file there)."""
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    with open(run_dir.parent / f".{run_dir.name}.lock", "a") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def open_or_start(run_dir: Path, cfg: DictConfig) -> TrialManager:
    """The trial manager of this job: the existing run continued, or a new one. ResumeMismatchError on a mismatch."""
    container = rundir.resolved_container(cfg)
    if not (run_dir / rundir.RUN_JSON).exists():
        manager = TrialManager.start(run_dir, cfg)
    else:
        if not (run_dir / rundir.RUN_CONFIG).exists():
            raise ResumeMismatchError(f"{run_dir} holds a run.json without {rundir.RUN_CONFIG}; it cannot be resumed")
        changes = identity_changes(rundir.load_config(run_dir), container)
        if changes:
            raise ResumeMismatchError(
                f"job {run_dir.name} ({run_dir}) holds a run of another experiment than its overrides give:\n  "
                + "\n  ".join(changes)
                + "\nUse a new hydra.sweep.dir for a different sweep."
            )
        manager = TrialManager.open(run_dir, container)
    info = rundir.read_run_json(run_dir)
    if info.get("primary_metric") != manager.experiment.primary_metric:  # the sweep table's metric
        info["primary_metric"] = manager.experiment.primary_metric
        rundir.write_run_json(run_dir, info)
    return manager


def run_job(run_dir: str | Path, cfg: DictConfig) -> dict[str, Any]:
    """Run (or continue) the job in ``run_dir``; never raises for bad input or divergence: the outcome says it."""
    run_dir = Path(run_dir)
    with job_lock(run_dir):
        try:
            manager = open_or_start(run_dir, cfg)
        except IlcError as e:
            _remove_if_empty_run(run_dir)
            log.error("%s", e)
            return {"status": "failed", "code": CODES["failed"], "message": str(e)}
        try:
            result = manager.run()
        except DivergenceError as e:
            log.error("%s", e)
            return {"status": "diverged", "code": CODES["diverged"], "message": str(e)}
    log.info("%s: %s", result.status, result.message)
    return {"status": result.status, "code": CODES.get(result.status, 1), "message": result.message}


def _remove_if_empty_run(run_dir: Path) -> None:
    """Hydra creates the job dir before validation; remove it if nothing of ours was written there."""
    if run_dir.is_dir() and not (run_dir / rundir.RUN_JSON).exists():
        ours = [p for p in run_dir.iterdir() if p.name != ".hydra" and not p.name.endswith(".log")]
        if not ours:
            shutil.rmtree(run_dir, ignore_errors=True)
