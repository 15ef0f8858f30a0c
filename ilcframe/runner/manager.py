"""The trial manager: runs trials 1..N of one experiment, persisting everything a resume needs.

Per trial k (the order is what makes a SIGKILL at any moment recoverable):

    1. record_k = experiment.run_trial(memory_{k-1}, k, rng_k)          rng_k from (campaign.seed, k) only
    2. logs/trial_k.mcap               written as .partial, fsynced, renamed
    3. memory_k = learner.update(memory_{k-1}, record_k, k)             (failed trial: memory_k = memory_{k-1})
    4. memory/<k>/                     written to a temp dir, fsynced, renamed
    5. ledger.jsonl += line k          fsynced  <- the commit point of trial k
    6. memory/last = k; summary.json, convergence.png, run.json refreshed

A resume trusts the ledger: the newest complete line is the last committed trial; anything newer (a torn line, a
memory dir or log of a trial whose line never landed, a *.partial) is set aside, moved into ``uncommitted/<time>/``
(never deleted: :mod:`ilcframe.rundir.uncommitted`), and that trial is rerun. Because the learner is a pure function
of (memory, record) and a trial's randomness depends only on (seed, k), the rerun gives the same numbers, and a
killed-and-resumed campaign ends bit-identical to an uninterrupted one. Start has its own commit point, run.json
written last: a start killed before it is begun again (its leftovers set aside) by the same command. The tests kill
the process at each of these steps (:mod:`ilcframe.rundir.crashpoints`). The commands hold the run dir's lock
(:mod:`ilcframe.rundir.lock`) throughout, so two processes never work in one run dir.

Stop rules: n_trials reached (status ``done``); primary metric <= campaign.tol (``converged``); a failed trial under
fault_policy=stop (``stopped``); divergence — a non-finite metric or memory, or the primary metric above
divergence_factor times the first good trial's, or a DivergenceError raised by the trial itself (its simulation
blew up) (``diverged``: the diverging trial is *not* committed, the last good
memory stays ``memory/last``, and :class:`~ilcframe.errors.DivergenceError` is raised for the CLI).

Contract checks (:func:`check_record`, :func:`check_memory`): an ``ok`` record must carry every metric the
experiment declares, each a real number; every memory (the one loaded on resume, and each the learner returns)
must have exactly the keys, shapes and dtypes of ``learner.initial()``. A breach raises
:class:`~ilcframe.errors.ContractError` at once, before anything of that trial is committed (a missing primary
metric would otherwise become NaN, the reference of divergence detection, and switch it off).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ilcframe import rundir
from ilcframe.config.campaign import CampaignConfig
from ilcframe.errors import ConfigError, ContractError, DivergenceError, PlantError, RunDirError
from ilcframe.experiment import Experiment, build_experiment, typed_section
from ilcframe.rundir import (
    MemoryStore,
    append_entry,
    crashpoints,
    log_name,
    log_trial,
    read_ledger,
    repair_ledger,
    step_name,
)
from ilcframe.rundir.crashpoints import crash_point
from ilcframe.runner import outputs
from ilcframe.runner.seeding import trial_rng

log = logging.getLogger(__name__)


#: the exit status of ``python -m ilcframe`` (and of a sweep job) for each way a campaign ends
EXIT_CODES = {"done": 0, "converged": 0, "diverged": 1, "failed": 2, "stopped": 3}


@dataclass
class CampaignResult:
    run_dir: Path
    status: str  # done | converged | stopped | diverged
    n_completed: int
    message: str


class TrialManager:
    """Owns one run directory. Use :meth:`start` for a new run and :meth:`open` (via ``resume``) to continue one."""

    def __init__(self, run_dir: Path, container: dict[str, Any], experiment: Experiment):
        self.run_dir = Path(run_dir)
        self.container = container
        self.cfg: DictConfig = OmegaConf.create(container)
        self.campaign: CampaignConfig = typed_section(self.cfg.get("campaign"), CampaignConfig, "campaign")
        self.experiment = experiment
        self.memory = MemoryStore(self.run_dir)
        self.ledger_path = self.run_dir / rundir.LEDGER
        self.logs = self.run_dir / rundir.LOGS_DIR

    # ---------------------------------------------------------------- creation
    @classmethod
    def start(cls, run_dir: str | Path, cfg: DictConfig | dict[str, Any]) -> TrialManager:
        """Validate the config and build the experiment first; only then write anything into ``run_dir``."""
        run_dir = Path(run_dir)
        container = rundir.resolved_container(cfg if isinstance(cfg, DictConfig) else OmegaConf.create(cfg))
        typed_section(container.get("campaign"), CampaignConfig, "campaign")
        if (run_dir / rundir.RUN_JSON).exists():
            raise RunDirError(
                f"{run_dir} already holds a run; continue it with `python -m ilcframe resume={run_dir}` "
                "or choose another hydra.run.dir"
            )
        experiment = _campaign_experiment(container)
        run_dir.mkdir(parents=True, exist_ok=True)
        self = cls(run_dir, container, experiment)
        crashpoints.set_trial(0)  # start: the write:<name>@0 points
        # a start killed before its run.json (its commit point) left these; they are set aside, and start begins anew
        leftovers = [run_dir / n for n in (rundir.RUN_CONFIG, rundir.LEDGER, rundir.MEMORY_DIR, rundir.LOGS_DIR)]
        rundir.set_aside(run_dir, leftovers, "left by a start that did not finish")
        self.logs.mkdir(exist_ok=True)
        rundir.save_config(run_dir, container)
        crash_point("start.config_saved")
        self.memory.save(0, experiment.learner.initial())
        self.memory.set_last(0)
        crash_point("start.memory_saved")
        info = rundir.new_run_info(experiment.name, self.campaign.seed, rundir.config_hash(container))
        info.update(n_trials=self.campaign.n_trials, primary_metric=experiment.primary_metric)
        rundir.write_run_json(run_dir, info)  # the commit point of start
        return self

    @classmethod
    def open(cls, run_dir: str | Path, container: dict[str, Any]) -> TrialManager:
        """Open an existing run with an (already checked) config; repairs what a crash left behind.

        Everything is checked before anything is changed: run.json, the ledger, and the memory after the last
        committed trial must read. What lies beyond the ledger's last line is the trial that was in flight (its
        log, its memory step, temporaries): it is set aside (``uncommitted/``). More than that one trial beyond it
        means the ledger lost committed trials: refused, naming what is there."""
        run_dir = Path(run_dir)
        experiment = _campaign_experiment(container)
        self = cls(run_dir, container, experiment)
        info = rundir.read_run_json(run_dir)
        ledger = read_ledger(self.ledger_path)
        k_done = ledger.k_done
        if not self.memory.root.is_dir():
            raise RunDirError(f"{self.memory.root} is missing: the run's learned memory is gone, and the campaign "
                              f"cannot continue after trial {k_done} without it; restore the directory from a backup")
        steps = self.memory.uncommitted(k_done)
        logs = [p for p in self.logs.glob("*") if p.name.endswith(rundir.PARTIAL_SUFFIX)
                or (log_trial(p) or 0) > k_done]
        _check_nothing_committed_beyond(run_dir, ledger, steps, logs)
        self.memory.load(k_done)  # RunDirError naming the step if it is missing or damaged
        for problem in ledger.problems:
            log.warning("%s", problem)
        if ledger.torn:
            rundir.keep_copy(run_dir, self.ledger_path, "its last line was torn by a crash")
            repair_ledger(self.ledger_path, ledger)
        rundir.set_aside(run_dir, [*steps, *logs], f"written by trial {k_done + 1}, which did not commit")
        if self.memory.last() != k_done:
            self.memory.set_last(k_done)
        rundir.save_config(run_dir, container)
        info.update(status="running", n_trials=self.campaign.n_trials, primary_metric=experiment.primary_metric)
        info.pop("diverged", None)
        info.pop("plant_error", None)
        rundir.record_code(info)
        rundir.write_run_json(run_dir, info)
        return self

    # ---------------------------------------------------------------- the loop
    def run(self) -> CampaignResult:
        entries = read_ledger(self.ledger_path).entries
        k_done = entries[-1]["k"] if entries else 0
        memory = self.memory.load(k_done)
        exp, camp = self.experiment, self.campaign
        spec = memory_spec(exp.learner.initial())
        check_memory(spec, memory, f"the memory loaded from memory/{step_name(k_done)}")
        primary = exp.primary_metric
        ref = next((e["metrics"][primary] for e in entries if e["status"] == "ok"), None)
        status, message = "done", ""
        if k_done >= camp.n_trials:
            message = f"all {camp.n_trials} trials already completed"
        bar = _progress(camp, exp.name, k_done)
        try:
            for k in range(k_done + 1, camp.n_trials + 1):
                t0 = time.perf_counter()
                crashpoints.set_trial(k)
                try:
                    record = exp.run_trial(memory, k, trial_rng(camp.seed, k))
                    check_record(exp, record, k)
                except PlantError as e:
                    status, message = self._plant_stopped(k, e)
                    break
                except DivergenceError as e:  # the trial's own simulation blew up (e.g. unstable gains)
                    return self._diverged(k, None, str(e), entries)
                log_rel = log_name(k)
                digest = self._write_log(record, k, log_rel)
                crash_point("trial.log_written", k)
                value = record.metrics.get(primary, math.nan)
                if record.status == "ok":
                    bad = _divergence(record.metrics, value, ref, camp.divergence_factor)
                    new_memory = exp.learner.update(memory, record, k) if not bad else memory
                    if not bad:
                        check_memory(spec, new_memory, f"learner.update after trial {k}")
                    if not bad and not all(np.all(np.isfinite(v)) for v in new_memory.values()):
                        bad = "the learner produced a non-finite feedforward"
                    if bad:
                        return self._diverged(k, record, bad, entries)
                else:
                    new_memory = memory
                self.memory.save(k, new_memory)
                crash_point("trial.memory_saved", k)
                entry = {
                    "k": k, "status": record.status, "metrics": record.metrics, "log": log_rel,
                    "log_sha256": digest, "memory": f"{rundir.MEMORY_DIR}/{step_name(k)}",
                    "wall_s": round(time.perf_counter() - t0, 4), "fault": record.info.get("fault"),
                }
                append_entry(self.ledger_path, entry)
                crash_point("trial.ledger_appended", k)
                self.memory.set_last(k)
                crash_point("trial.last_set", k)
                entries.append(entry)
                memory = new_memory
                if record.status == "ok" and ref is None:
                    ref = value
                self._refresh(entries, "running")
                crash_point("trial.outputs_written", k)
                _tick(bar, primary, value, record.status)
                if record.status != "ok":
                    log.warning("trial %d failed: %s", k, record.info.get("fault", "no reason given"))
                    if camp.fault_policy == "stop":
                        status = "stopped"
                        message = f"trial {k} failed ({record.info.get('fault')}); fault_policy=stop"
                        break
                    continue
                if camp.tol is not None and value <= camp.tol:
                    status, message = "converged", f"{primary} = {value:.4g} <= tol {camp.tol} at trial {k}"
                    break
        finally:
            if bar is not None:
                bar.close()
            _close(exp)
        if not message:
            message = f"completed {len(entries)} trials"
        self._refresh(entries, status)
        self._set_status(status)
        return CampaignResult(self.run_dir, status, len(entries), message)

    # ---------------------------------------------------------------- helpers
    def _write_log(self, record, k: int, rel: str) -> str:
        from ilcframe.recording import write_trial

        meta = {"experiment": self.experiment.name, "seed": self.campaign.seed,
                "config_hash": rundir.config_hash(self.container)}
        return write_trial(self.run_dir / rel, record, k, meta)

    def _refresh(self, entries: list[dict[str, Any]], status: str) -> None:
        exp = self.experiment
        outputs.write_summary(self.run_dir, exp.name, status, exp.metrics, entries)
        if status != "running":  # the figure (0.3-0.8 s) is drawn once, when the run stops; summary.json is current
            outputs.write_convergence_png(self.run_dir, exp.name, exp.metrics, exp.primary_metric, entries)

    def _set_status(self, status: str, **extra: Any) -> None:
        info = rundir.read_run_json(self.run_dir)
        info.update(status=status, n_completed=self._n_committed(), **extra)
        rundir.write_run_json(self.run_dir, info)

    def _n_committed(self) -> int:
        return len(read_ledger(self.ledger_path).entries)

    def _plant_stopped(self, k: int, e: PlantError) -> tuple[str, str]:
        """A plant that refused or was lost: trial k is not committed (nothing of it was written); resume reruns it."""
        log.error("trial %d: %s", k, e)
        self._set_status("running", plant_error={"k": k, "error": type(e).__name__, "message": str(e)})
        return "stopped", f"trial {k} not run: {e}"

    def _diverged(self, k: int, record, why: str, entries: list[dict[str, Any]]) -> CampaignResult:
        msg = (f"trial {k} diverged: {why}. The run is marked diverged; memory/last still holds the memory after "
               f"trial {k - 1}. Lower the learning gains, or raise campaign.divergence_factor and resume.")
        self._refresh(entries, "diverged")
        self._set_status("diverged", diverged={"k": k, "reason": why, "metrics": record.metrics if record else {}})
        raise DivergenceError(msg)


def _check_nothing_committed_beyond(run_dir: Path, ledger, steps: list[Path], logs: list[Path]) -> None:
    """A crash leaves at most the trial after the ledger's last one uncommitted; memory steps or logs of later
    trials mean the ledger lost lines of committed trials (deleted, or restored from an older copy)."""
    k_done = ledger.k_done
    beyond = sorted({int(p.name) for p in steps if p.name.isdigit()} | {log_trial(p) or 0 for p in logs})
    lost = [k for k in beyond if k > k_done + 1]
    if not lost:
        return
    where = "is missing" if not (run_dir / rundir.LEDGER).exists() else f"ends at trial {k_done}"
    raise RunDirError(
        f"{run_dir / rundir.LEDGER} {where}, but memory steps or logs of trials {beyond[0]}..{beyond[-1]} exist: "
        "those trials were committed and their ledger lines are lost. Nothing was changed; restore ledger.jsonl "
        "from a backup to resume")


def _campaign_experiment(container: dict[str, Any]) -> Experiment:
    """The experiment as this campaign drives it: its plant in another process if ``plant.remote`` is set
    (:mod:`ilcframe.plant`), its trials streamed to Foxglove if ``campaign.live`` (:mod:`ilcframe.live`)."""
    cfg = OmegaConf.create(container)
    camp = typed_section(cfg.get("campaign"), CampaignConfig, "campaign")
    plant = container.get("plant")
    from ilcframe.plant.link import PlantLink

    if plant is not None and not isinstance(plant, dict):
        raise ConfigError("plant", f"must be a mapping of keys, got {plant!r:.60}",
                          "remote, retries, timeout_s, token and the experiment's own plant keys")
    PlantLink.from_section(plant)  # the link keys are checked in process too
    if not isinstance(plant, dict) or plant.get("remote") is None:
        exp = build_experiment(cfg)
    else:
        try:
            from ilcframe.plant.remote import campaign_experiment  # pyzmq: only for a remote plant
        except ImportError as e:
            raise ConfigError("plant.remote", f"a remote plant needs pyzmq ({e})",
                              "pip install 'ilcframe[rig]'") from None
        exp = campaign_experiment(cfg)
    if not camp.live:
        return exp
    from ilcframe.live import live_experiment

    try:
        return live_experiment(exp, camp)
    except Exception:
        _close(exp)
        raise


def _close(exp: Experiment) -> None:
    """Release what a wrapped experiment holds (a plant connection, the live server)."""
    close = getattr(exp, "close", None)
    if callable(close):
        close()


def check_record(exp: Experiment, record: Any, k: int) -> None:
    """An ``ok`` record of trial k carries every declared metric as a real number (ContractError otherwise)."""
    if record.status not in ("ok", "failed"):
        raise ContractError(f"experiment {exp.name!r}, trial {k}: record status {record.status!r} "
                            "(allowed: ok, failed)")
    if exp.primary_metric not in exp.metrics:
        raise ContractError(f"experiment {exp.name!r}: primary_metric {exp.primary_metric!r} is not among its "
                            f"declared metrics ({', '.join(exp.metrics)})")
    if record.status != "ok":
        return
    missing = [m for m in exp.metrics if m not in record.metrics]
    if missing:
        raise ContractError(f"experiment {exp.name!r}, trial {k}: the record lacks declared metric(s) "
                            f"{', '.join(missing)} (it has: {', '.join(record.metrics) or 'none'})")
    bad = [m for m, v in record.metrics.items()
           if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating))]
    if bad:
        raise ContractError(f"experiment {exp.name!r}, trial {k}: metric(s) {', '.join(bad)} are not real numbers "
                            f"({', '.join(type(record.metrics[m]).__name__ for m in bad)})")


MemorySpec = dict[str, tuple[tuple[int, ...], np.dtype]]


def memory_spec(memory: Any) -> MemorySpec:
    """The keys, shapes and dtypes of a learner's ``initial()`` memory."""
    if not isinstance(memory, dict) or not all(isinstance(v, np.ndarray) for v in memory.values()):
        raise ContractError(f"learner.initial() must return a dict of numpy arrays, got {type(memory).__name__}"
                            + (f" with {sorted(type(v).__name__ for v in memory.values())}"
                               if isinstance(memory, dict) else ""))
    return {name: (v.shape, v.dtype) for name, v in memory.items()}


def check_memory(spec: MemorySpec, memory: Any, where: str) -> None:
    """``memory`` has exactly the keys, shapes and dtypes of ``spec`` (ContractError naming what differs)."""
    if not isinstance(memory, dict):
        raise ContractError(f"{where}: a memory must be a dict of numpy arrays, got {type(memory).__name__}")
    if set(memory) != set(spec):
        extra, missing = sorted(set(memory) - set(spec)), sorted(set(spec) - set(memory))
        raise ContractError(f"{where}: memory keys differ from learner.initial()'s (extra: {extra or 'none'}, "
                            f"missing: {missing or 'none'})")
    for name, (shape, dtype) in spec.items():
        v = memory[name]
        if not isinstance(v, np.ndarray) or v.shape != shape or v.dtype != dtype:
            got = f"{v.shape} {v.dtype}" if isinstance(v, np.ndarray) else type(v).__name__
            raise ContractError(f"{where}: memory[{name!r}] is {got}, learner.initial() gives {shape} {dtype}")


def _divergence(metrics: dict[str, float], value: float, ref: float | None, factor: float) -> str | None:
    bad = [n for n, v in metrics.items() if not math.isfinite(v)]
    if bad:
        return f"non-finite metric(s) {', '.join(bad)}"
    if ref is not None and ref > 0 and value > factor * ref:
        return f"error {value:.4g} exceeds divergence_factor {factor} x first trial's {ref:.4g}"
    return None


def _progress(camp: CampaignConfig, name: str, k_done: int):
    if not camp.progress:
        return None
    from tqdm import tqdm

    return tqdm(total=camp.n_trials, initial=k_done, desc=name, unit="trial", dynamic_ncols=True)


def _tick(bar, primary: str, value: float, status: str) -> None:
    if bar is not None:
        bar.set_postfix_str(f"{primary}={value:.4g}" + ("" if status == "ok" else f" ({status})"))
        bar.update(1)
