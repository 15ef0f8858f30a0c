"""Tuning studies (``hydra.sweeper.study``): an Optuna study over campaign parameters in SQLite, resumable.

Each study trial is one ordinary, resumable run dir: job number = the study trial's number, so numbering continues
across resumes and no job dir is ever reused for another trial. The objective is read from the finished run
(:mod:`ilcframe.runner.sweep.objective`), not from the task's return value. The search space comes from
``hydra.sweeper.params`` (``interval(a, b)``, ``tag(log, interval(a, b))``, ``range(...)``, ``choice(...)``:
the grammar of Hydra's Optuna sweeper, whose override-to-distribution conversion is reused) and from sweep
overrides on the command line; other overrides are fixed for every trial.

Resume (the same command with the same ``hydra.sweep.dir``, or ``resume=<sweep_dir>``):

- ``n_trials`` is the study's total: finished study trials (complete or failed) count toward it;
- a study trial left RUNNING by a killed driver is run again in its own run dir, which resumes from its ledger, and
  then told its value: it is counted once (a trial killed before its parameters were drawn is marked failed and
  ``abandoned``, not counted);
- the search space, the fixed overrides and the objective are stored in the study (user attributes); a resume with
  different ones is refused, naming them.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import optuna
from hydra.core.plugins import Plugins
from hydra_plugins.hydra_optuna_sweeper._impl import create_params_from_overrides
from omegaconf import DictConfig, OmegaConf
from optuna.distributions import distribution_to_json
from optuna.trial import TrialState

from ilcframe import rundir
from ilcframe.errors import IlcError, ResumeMismatchError
from ilcframe.runner.sweep import launch, report
from ilcframe.runner.sweep.grid import sweep_argv
from ilcframe.runner.sweep.manifest import Job, write_manifest
from ilcframe.runner.sweep.objective import Objective
from ilcframe.runner.sweep.storage import open_storage

log = logging.getLogger(__name__)

ABANDONED = "ilcframe_abandoned"
SPACE_ATTR = "ilcframe_study"


class StudySweeper:
    def __init__(self, sampler: Any, direction: str = "minimize", storage: str | None = None,
                 study_name: str | None = None, n_trials: int = 20, n_jobs: int = 1,
                 params: DictConfig | None = None, objective: DictConfig | None = None) -> None:
        if n_trials < 1 or n_jobs < 1:
            raise IlcError(f"hydra.sweeper: n_trials ({n_trials}) and n_jobs ({n_jobs}) must be >= 1")
        self.sampler = sampler if sampler is not None else optuna.samplers.TPESampler(seed=0)
        self.direction, self.storage = str(direction), storage
        self.study_name, self.n_trials, self.n_jobs = study_name, int(n_trials), int(n_jobs)
        self.params = dict(params or {})
        self.objective = Objective.from_config(objective or {})

    def setup(self, *, hydra_context, task_function, config: DictConfig) -> None:
        self.hydra_context, self.config = hydra_context, config
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config)

    # ------------------------------------------------------------------ the study
    def sweep(self, arguments: list[str]) -> Any:
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        return report.driving(sweep_dir, lambda: self._sweep(sweep_dir, arguments), when_refused=None)

    def _sweep(self, sweep_dir: Path, arguments: list[str]) -> Any:
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / "multirun.yaml")
        self.storage = self.storage or f"sqlite:///{sweep_dir.resolve() / 'study.db'}"
        self.study_name = self.study_name or str(self.config.get("experiment_name", "study"))
        try:
            space, fixed = create_params_from_overrides([*(f"{k}={v}" for k, v in self.params.items()), *arguments])
            for name in fixed:
                space.pop(name, None)
            study = optuna.create_study(study_name=self.study_name, storage=open_storage(self.storage),
                                        sampler=self.sampler,
                                        direction=self.direction, load_if_exists=True)
            self._check_same_study(study, space, fixed)
        except (IlcError, ValueError) as e:
            report.refused(sweep_dir, str(e))
            return None
        log.info("study %s in %s: %d of %d study trials finished", study.study_name, self.storage,
                 self._n_counted(study), self.n_trials)
        self.jobs: dict[int, Job] = {}
        argv = sweep_argv(self.config)
        extra = {"study_name": study.study_name, "storage": self.storage}
        stale = self._stale_trials(study, space)
        self._run(study, stale, fixed, sweep_dir, argv, extra)  # interrupted study trials first, in their own dirs
        while (to_go := self.n_trials - self._n_counted(study)) > 0:
            trials = [study.ask(fixed_distributions=space) for _ in range(min(self.n_jobs, to_go))]
            self._run(study, trials, fixed, sweep_dir, argv, extra)
        for frozen in study.get_trials(deepcopy=False):  # jobs of earlier runs of the study, for the manifest
            if frozen.number not in self.jobs and "job_dir" in frozen.user_attrs:
                self.jobs[frozen.number] = Job(frozen.number, frozen.user_attrs.get("overrides", []),
                                               sweep_dir / frozen.user_attrs["job_dir"])
        write_manifest(sweep_dir, "study", argv, list(self.jobs.values()), **extra)
        self._write_results(study, sweep_dir)
        report.finish(sweep_dir)
        return None

    def _run(self, study, trials, fixed: dict[str, Any], sweep_dir: Path, argv, extra) -> None:
        if not trials:
            return
        todo = []
        for trial in trials:
            overrides = [f"{k}={v}" for k, v in trial.params.items()] + [f"{k}={v}" for k, v in fixed.items()]
            job = Job(trial.number, overrides,
                      launch.job_dir(self.hydra_context, self.config, overrides, trial.number))
            trial.set_user_attr("overrides", overrides)
            trial.set_user_attr("job_dir", str(job.run_dir.relative_to(sweep_dir)))
            self.jobs[trial.number] = job
            todo.append((trial, job))
        write_manifest(sweep_dir, "study", argv, list(self.jobs.values()), **extra)
        launch.launch(self.launcher, [job for _, job in todo])
        for trial, job in todo:
            value = self.objective.of_run(job.run_dir) if rundir.is_run_dir(job.run_dir) else None
            if value is None:
                log.warning("study trial %d (job %s) has no objective (run %s); it counts as failed",
                            trial.number, job.name, job.refresh()["status"])
                study.tell(trial.number, state=TrialState.FAIL)
            else:
                study.tell(trial.number, value)
        write_manifest(sweep_dir, "study", argv, list(self.jobs.values()), **extra)

    # ------------------------------------------------------------------ resume
    def _check_same_study(self, study, space: dict[str, Any], fixed: dict[str, Any]) -> None:
        """Store the study's definition on first use; refuse a resume that changes it, naming what changed."""
        mine = {"space": {k: json.loads(distribution_to_json(d)) for k, d in sorted(space.items())},
                "fixed": {k: str(v) for k, v in sorted(fixed.items())},
                "objective": {"metric": self.objective.metric, "reduce": self.objective.reduce,
                              "diverged": self.objective.diverged},
                "direction": self.direction}
        saved = study.user_attrs.get(SPACE_ATTR)
        if saved is None:
            if study.get_trials(deepcopy=False):
                raise ResumeMismatchError(f"study {study.study_name!r} in {self.storage} has trials but was not "
                                          "made by ilcframe; use another study_name or storage")
            study.set_user_attr(SPACE_ATTR, mine)
            return
        diffs = []
        for part in ("space", "fixed", "objective"):
            for key in sorted(set(saved[part]) | set(mine[part])):
                old, new = saved[part].get(key, "<absent>"), mine[part].get(key, "<absent>")
                if old != new:
                    diffs.append(f"{part} {key}: {old} -> {new}")
        if saved["direction"] != mine["direction"]:
            diffs.append(f"direction: {saved['direction']} -> {mine['direction']}")
        if diffs:
            raise ResumeMismatchError(
                f"study {study.study_name!r} in {self.storage} was defined differently; resume refused:\n  "
                + "\n  ".join(diffs) + "\nOnly hydra.sweeper.n_trials (the study's total) and n_jobs may change; "
                "use a new study_name or hydra.sweep.dir for a new study.")

    def _stale_trials(self, study, space: dict[str, Any]) -> list[optuna.Trial]:
        """Study trials a killed driver left RUNNING, as Trial handles to finish; those without all parameters
        drawn are failed and marked abandoned (they do not count)."""
        out = []
        for frozen in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
            trial = optuna.Trial(study, frozen._trial_id)
            if set(frozen.params) != set(space):
                trial.set_user_attr(ABANDONED, True)
                study.tell(frozen.number, state=TrialState.FAIL)
                log.warning("study trial %d was killed before its parameters were drawn: abandoned", frozen.number)
                continue
            log.info("study trial %d was interrupted; its run dir is resumed", frozen.number)
            out.append(trial)
        return out

    @staticmethod
    def _n_counted(study) -> int:
        return sum(1 for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.FAIL))
                   if not t.user_attrs.get(ABANDONED))

    def _write_results(self, study, sweep_dir: Path) -> None:
        done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        if not done:
            return
        best = study.best_trial
        OmegaConf.save(OmegaConf.create({"name": "optuna", "study_name": study.study_name,
                                         "best_trial": best.number, "best_params": best.params,
                                         "best_value": best.value, "n_complete": len(done)}),
                       sweep_dir / "optimization_results.yaml")
