"""Experiment ``tendon_tap`` (SPEC §3): noisy taps of the tendon-driven index finger under iLQG, MPPI or deep FBSDE.

One trial is one noisy episode of the tap (:mod:`ilcframe.tendon.common`): the finger starts at rest
at theta_0 and the chosen controller (``controller.name``, :mod:`ilcframe.tendon.controllers`) drives
it for 0.42 s on the Euler–Maruyama plant (sigma = 0.1 on the tendon tensions), at the controller's own step
``controller.dt`` (0.01 s for iLQG and MPPI, 0.02 s for FBSDE, as in the paper). Nothing is learned across trials:
the learner keeps an empty memory, and the campaign gives the mean and spread over the trials (the paper's 128).

Config sections: ``finger`` (:class:`~ilcframe.tendon.params.FingerParams`), ``task``
(:class:`~ilcframe.tendon.common.TapTask`), ``sim`` (:class:`TapSim`), ``controller``.
A trial's randomness: ``rng.spawn(2)`` -> (plant noise, controller sampling), so it depends on the trial's rng only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from omegaconf import DictConfig

from ilcframe.errors import DivergenceError
from ilcframe.experiment import Memory, check, typed_section
from ilcframe.signals import TrialRecord
from ilcframe.tendon.common import METRICS, TapTask, tap_metrics, tap_record
from ilcframe.tendon.controllers import TapController, make_controller
from ilcframe.tendon.model import TendonFinger
from ilcframe.tendon.params import FingerParams
from ilcframe.tendon.sim import simulate


@dataclass(frozen=True)
class TapSim:
    """Plant integration: ``substeps`` semi-implicit EM steps per control step (1 = the paper's discrete model)."""

    substeps: int = 1

    def __post_init__(self) -> None:
        check(self.substeps >= 1, "substeps", "must be >= 1")


class KeepMemory:
    """The tap learns nothing between trials: its memory is empty and stays so."""

    def initial(self) -> Memory:
        return {}

    def update(self, memory: Memory, record: TrialRecord, k: int) -> Memory:
        return dict(memory)


def failed_record(fault: str, info: dict[str, Any]) -> TrialRecord:
    return TrialRecord(t=np.zeros(1), signals={}, metrics={}, status="failed", info={"fault": fault, **info})


class TendonTap:
    name = "tendon_tap"
    metrics = METRICS
    primary_metric = "terminal_error_rad"

    def __init__(self, finger: TendonFinger, task: TapTask, controller: TapController, sim: TapSim):
        self.finger, self.task, self.controller, self.sim = finger, task, controller, sim
        self.learner = KeepMemory()
        self.n_steps = task.n_steps(controller.dt)

    def run_trial(self, memory: Memory, k: int, rng: np.random.Generator) -> TrialRecord:
        plant_rng, ctrl_rng = rng.spawn(2)
        info: dict[str, Any] = {"controller": self.controller.name, "dt": self.controller.dt, "k": k}
        info.update(self.controller.prepare())
        t0 = time.perf_counter()
        policy = self.controller.policy(ctrl_rng)
        try:
            res = simulate(
                self.finger, self.task.x0, policy, self.n_steps, self.controller.dt, plant_rng, self.sim.substeps
            )
        except DivergenceError as e:
            return failed_record(str(e), info)
        info["trial_wall_s"] = time.perf_counter() - t0
        if hasattr(self.controller, "sample_steps"):
            info["mppi_sample_steps"] = int(self.controller.sample_steps)
        metrics = tap_metrics(res, self.task, self.controller.cost, self.controller.dt)
        return tap_record(res, self.task, metrics, info)


def build_parts(cfg: DictConfig) -> tuple[FingerParams, TapTask, TapSim]:
    return (
        typed_section(cfg.get("tendon_finger"), FingerParams, "tendon_finger"),
        typed_section(cfg.get("task"), TapTask, "task"),
        typed_section(cfg.get("sim"), TapSim, "sim"),
    )


def build(cfg: DictConfig) -> TendonTap:
    params, task, sim = build_parts(cfg)
    finger = TendonFinger(params)
    return TendonTap(finger, task, make_controller(cfg.get("controller"), finger, task), sim)
