"""One job of a sweep, run inside the launcher's process: start its run, or continue the run already in its dir.

A re-launched job (the sweep re-run with the same ``hydra.sweep.dir``, or ``resume=<sweep_dir>``) finds its run dir:

- no run.json: a new run (:meth:`TrialManager.start`);
- a run whose saved experiment equals this job's config, resumable keys aside (``campaign.n_trials`` ...): the run
  is continued from its ledger (:meth:`TrialManager.open`) — a killed job resumes, a finished one is extended when
  ``campaign.n_trials`` was raised, and is left as it is otherwise;
- a run of another experiment: refused, naming the changed keys (as single-run resume does).

The job holds its run dir's lock (:mod:`ilcframe.rundir.lock`) while it works, so a job still running from a
killed driver (an orphaned worker) and its re-launch never write the same run dir at once: the second is refused
(its outcome ``failed``, naming the holder), and re-running the sweep once the first has ended continues the job.
The outcome goes back to the sweeper as a small dict (status, code, message); the run dir stays the truth.
"""

from __future__ import annotations

import contextlib
import logging
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from ilcframe import rundir
from ilcframe.errors import DivergenceError, IlcError, ResumeMismatchError
from ilcframe.runner.manager import EXIT_CODES, TrialManager

log = logging.getLogger(__name__)

def open_or_start(run_dir: Path, cfg: DictConfig) -> TrialManager:
    """The trial manager of this job: the existing run continued, or a new one. ResumeMismatchError on a mismatch."""
    container = rundir.resolved_container(cfg)
    if not (run_dir / rundir.RUN_JSON).exists():
        manager = TrialManager.start(run_dir, cfg)
    else:
        if not (run_dir / rundir.RUN_CONFIG).exists():
            raise ResumeMismatchError(f"{run_dir} holds a run.json without {rundir.RUN_CONFIG}; it cannot be resumed")
        changes = rundir.identity_changes(rundir.load_config(run_dir), container)
        if changes:
            raise ResumeMismatchError(
                f"job {run_dir.name} ({run_dir}) holds a run of another experiment than its overrides give:\n  "
                + "\n  ".join(changes)
                + "\nUse a new hydra.sweep.dir for a different sweep."
            )
        manager = TrialManager.open(run_dir, container)
    return manager


def failed_outcome(message: str) -> dict[str, Any]:
    """The outcome of a job that could not run (bad input, its dir held by another process)."""
    return {"status": "failed", "code": EXIT_CODES["failed"], "message": message}


def run_job(run_dir: str | Path, cfg: DictConfig) -> dict[str, Any]:
    """Run (or continue) the job in ``run_dir``; never raises for bad input or divergence: the outcome says it."""
    run_dir = Path(run_dir)
    with contextlib.ExitStack() as held:
        try:
            held.enter_context(rundir.exclusive(run_dir))
        except IlcError as e:  # another process (an orphaned worker of a killed driver) works in this job's dir
            log.error("%s", e)
            return failed_outcome(str(e))
        return _run_locked(run_dir, cfg)


def _run_locked(run_dir: Path, cfg: DictConfig) -> dict[str, Any]:
    try:
        manager = open_or_start(run_dir, cfg)
    except IlcError as e:
        rundir.remove_unstarted(run_dir)
        log.error("%s", e)
        return failed_outcome(str(e))
    try:
        result = manager.run()
    except DivergenceError as e:
        log.error("%s", e)
        return {"status": "diverged", "code": EXIT_CODES["diverged"], "message": str(e)}
    log.info("%s: %s", result.status, result.message)
    return {"status": result.status, "code": EXIT_CODES.get(result.status, 1), "message": result.message}
