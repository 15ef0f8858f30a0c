"""Which jobs of a sweep still have work to do, and launching just those with their own job numbers.

Every job's config is composed as the launcher will compose it (Hydra's ``load_sweep_config``), which also gives
its run dir (``hydra.sweep.dir`` / ``hydra.sweep.subdir`` with ``hydra.job.num``). Then, from the run dir:

    no run                                          -> launch (a new run)
    a run of the same experiment, finished, and the
      resumable keys (campaign.n_trials, ...) unchanged -> skip
    a run of the same experiment otherwise          -> launch (it resumes from its ledger, or is extended)
    a run of another experiment                     -> refuse the whole sweep before anything is launched

A launcher numbers the jobs of one ``launch`` call ``initial_job_idx, initial_job_idx + 1, ...``; to keep every
job in its own dir, the jobs to launch are grouped into runs of consecutive numbers, one ``launch`` call each.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, JobStatus
from omegaconf import DictConfig, OmegaConf, open_dict
from omegaconf.errors import OmegaConfBaseException

from ilcframe import rundir
from ilcframe.config.campaign import RESUMABLE_KEYS
from ilcframe.errors import ResumeMismatchError
from ilcframe.runner.sweep.load import FINISHED
from ilcframe.runner.sweep.manifest import Job

log = logging.getLogger(__name__)


def job_dir(hydra_context, config: DictConfig, overrides: Sequence[str], num: int) -> Path:
    """The job's run dir; composes the job's config only if ``hydra.sweep.subdir`` is not Hydra's default."""
    if OmegaConf.to_container(config.hydra.sweep, resolve=False).get("subdir") == "${hydra.job.num}":
        return Path(str(config.hydra.sweep.dir)) / str(num)
    return compose_job(hydra_context, config, overrides, num)[0].run_dir


def compose_job(hydra_context, config: DictConfig, overrides: Sequence[str], num: int) -> tuple[Job, DictConfig]:
    """The job's config as its launcher will see it, and the :class:`Job` (number, overrides, run dir)."""
    cfg = hydra_context.config_loader.load_sweep_config(config, list(overrides))
    with open_dict(cfg):
        cfg.hydra.job.id = f"job_id_for_{num}"
        cfg.hydra.job.num = num
    run_dir = Path(str(cfg.hydra.sweep.dir)) / str(cfg.hydra.sweep.subdir)
    return Job(num=num, overrides=list(overrides), run_dir=run_dir), cfg


def needs_launch(job: Job, cfg: DictConfig) -> bool:
    """False for a finished job whose config is unchanged; ResumeMismatchError for a run of another experiment."""
    if not (job.run_dir / rundir.RUN_JSON).is_file() or not (job.run_dir / rundir.RUN_CONFIG).is_file():
        return True
    saved = rundir.load_config(job.run_dir)
    new = task_container(cfg)
    if new is None:
        return True  # the job itself checks what it cannot be checked here
    changes = rundir.identity_changes(saved, new)
    if changes:
        raise ResumeMismatchError(
            f"job {job.name} ({' '.join(job.overrides) or 'no overrides'}) holds a run of another experiment: "
            + "; ".join(changes)
        )
    flat_old, flat_new = rundir.flatten(saved), rundir.flatten(new)
    resumable_same = all(flat_old.get(k) == flat_new.get(k) for k in RESUMABLE_KEYS)
    return not (resumable_same and job.refresh()["status"] in FINISHED)


def task_container(cfg: DictConfig) -> dict[str, Any] | None:
    """The job's resolved config without ``hydra`` (as the job saves it), or None if it needs the job's runtime."""
    task = cfg.copy()
    with open_dict(task):
        del task["hydra"]
    try:
        return OmegaConf.to_container(task, resolve=True)
    except OmegaConfBaseException:
        return None


def unchanged_and_finished(job: Job) -> bool:
    """The fast path of a re-run: the job's run finished under exactly these overrides (the caller has checked
    that no config file or schema changed since; see :func:`ilcframe.runner.sweep.fingerprint.fingerprint`)."""
    from ilcframe.runner.sweep.manifest import saved_overrides

    saved = saved_overrides(job.run_dir)
    if saved is None or sorted(saved) != sorted(job.overrides):
        return False
    return (job.run_dir / rundir.RUN_JSON).is_file() and job.refresh()["status"] in FINISHED


def plan(hydra_context, config: DictConfig, batches: Sequence[Sequence[str]], first_num: int = 0,
         configs_unchanged: bool = False) -> tuple[list[Job], list[Job]]:
    """All jobs of ``batches`` numbered from ``first_num``, and those of them to launch.

    ``configs_unchanged``: no config file or schema changed since the sweep's last manifest, so a finished job
    re-run with its saved overrides is skipped without composing its config (composition costs ~0.1-0.5 s a job).
    Raises ResumeMismatchError naming every job whose run dir holds another experiment."""
    jobs, todo, refused = [], [], []
    for i, overrides in enumerate(batches):
        num = first_num + i
        if configs_unchanged:
            job = Job(num=num, overrides=list(overrides), run_dir=job_dir(hydra_context, config, overrides, num))
            if unchanged_and_finished(job):
                jobs.append(job)
                continue
        job, cfg = compose_job(hydra_context, config, overrides, num)
        jobs.append(job)
        try:
            if needs_launch(job, cfg):
                todo.append(job)
        except ResumeMismatchError as e:
            refused.append(str(e))
    if refused:
        raise ResumeMismatchError(
            "sweep resume refused: these jobs' run dirs hold another experiment than their overrides give:\n  "
            + "\n  ".join(refused)
            + "\nOnly these keys may change when a sweep is re-run: " + ", ".join(RESUMABLE_KEYS)
            + ". Use a new hydra.sweep.dir for a different sweep."
        )
    return jobs, todo


def consecutive_groups(jobs: Sequence[Job]) -> list[list[Job]]:
    """[[3, 4, 5], [9], ...]: jobs grouped into runs of consecutive numbers."""
    groups: list[list[Job]] = []
    for job in sorted(jobs, key=lambda j: j.num):
        if groups and groups[-1][-1].num == job.num - 1:
            groups[-1].append(job)
        else:
            groups.append([job])
    return groups


def launch(launcher, jobs: Sequence[Job]) -> dict[int, Any]:
    """Launch ``jobs`` (each under its own number); job number -> the task's return value, or the exception."""
    out: dict[int, Any] = {}
    for group in consecutive_groups(jobs):
        returns: Sequence[JobReturn] = launcher.launch([j.overrides for j in group], initial_job_idx=group[0].num)
        for job, ret in zip(group, returns, strict=True):
            if ret.status == JobStatus.COMPLETED:
                out[job.num] = ret.return_value
            else:
                out[job.num] = ret._return_value  # the exception the job raised
            job.message = outcome_message(out[job.num])
            job.state = {}  # read again from its run dir
    return out


def outcome_message(value: Any) -> str | None:
    if isinstance(value, BaseException):
        return f"{type(value).__name__}: {value}"
    if isinstance(value, dict) and value.get("status") == "failed":
        return str(value.get("message"))
    return None

