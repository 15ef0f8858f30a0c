"""Experiment ``tendon_tap_ilc``: learning the tap across trials under a moment-arm mismatch (SPEC §3).

The controller plans with the nominal finger (``finger``); the plant's moment arms are ``plant.moment_arm_scale``
times larger (default 1.2: a 20 % error in every arm). iLQG's nominal (Xbar, Ubar) and gains K are computed once on
the nominal model; trial k applies the learned feedforward u_ff,k with the feedback

    u_t = clip(u_ff,k[t] + gamma K_t (x_t - Xbar_t), u_min, u_max)          (gamma = ilc.feedback_gain)

and records the tracking error e_k = thetabar - theta. Between trials the feedforward follows the norm-optimal
ILC law (:class:`ilcframe.learning.norm_optimal.NormOptimalILC`) on the lifted closed loop of the nominal model,

    G: delta theta_{1..N} = G delta u_{0..N-1},   delta x_{t+1} = (A_t + gamma B_t K_t) delta x_t + B_t delta u_t
    u_ff,k+1 = clip( u_ff,k + beta [ (G^T Qe G + s I)^-1 G^T Qe e_k ] , u_min, u_max )

with Qe = w_e I plus w_T on the final sample, beta = ilc.gain. Memory: {"u_ff": (N, 7)}, u_ff,1 = Ubar; the learner
is a pure function of (memory, record), so a resumed campaign continues exactly.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from ilcframe.config.sections import named_choice
from ilcframe.errors import ConfigError, DivergenceError
from ilcframe.experiment import Memory, check, typed_section
from ilcframe.learning.norm_optimal import NormOptimalILC
from ilcframe.signals import TrialRecord
from ilcframe.tendon.campaign import build_parts, failed_record
from ilcframe.tendon.common import METRICS, TapTask, pad_last, tap_metrics, tap_record
from ilcframe.tendon.controllers import IlqgTap, IlqgTapConfig
from ilcframe.tendon.ilqg import IlqgSolution
from ilcframe.tendon.model import TendonFinger
from ilcframe.tendon.sim import simulate


@dataclass(frozen=True)
class PlantMismatch:
    #: the plant's moment arms are this factor times the model's (1.2 = 20 % larger)
    moment_arm_scale: float = 1.2

    def __post_init__(self) -> None:
        check(self.moment_arm_scale > 0, "moment_arm_scale", "must be > 0")


@dataclass(frozen=True)
class IlcConfig:
    feedback_gain: float = 1.0
    gain: float = 1.0
    error_weight: float = 1.0
    terminal_weight: float = 50.0
    input_weight: float = 1e-4

    def __post_init__(self) -> None:
        check(self.feedback_gain >= 0, "feedback_gain", "must be >= 0")
        check(0 < self.gain <= 1, "gain", "must lie in (0, 1]")
        check(self.error_weight >= 0 and self.terminal_weight >= 0, "error_weight", "weights must be >= 0")
        check(self.input_weight > 0, "input_weight", "must be > 0 (it keeps the update well posed)")


def lifted_closed_loop(A: np.ndarray, B: np.ndarray, K: np.ndarray, gamma: float) -> np.ndarray:
    """G (N*3, N*7): joint angles theta_{1..N} against feedforward u_{0..N-1} of the time-varying closed loop.

    A (N, 13, 13), B (N, 13, 7), K (N, 7, 13); row block t is theta_{t+1}, column block j is u_j.
    """
    N = A.shape[0]
    Acl = A + gamma * B @ K
    G = np.zeros((N * 3, N * 7))
    for j in range(N):
        P = B[j]
        for t in range(j, N):
            G[3 * t : 3 * t + 3, 7 * j : 7 * j + 7] = P[:3]
            if t + 1 < N:
                P = Acl[t + 1] @ P
    return G


class NormOptimalTapLearner:
    def __init__(self, ilc: NormOptimalILC, u0: np.ndarray, u_min: np.ndarray, u_max: np.ndarray, gain: float):
        self.ilc, self.u0, self.u_min, self.u_max, self.gain = ilc, u0, u_min, u_max, gain

    def initial(self) -> Memory:
        return {"u_ff": self.u0.copy()}

    def update(self, memory: Memory, record: TrialRecord, k: int) -> Memory:
        u = memory["u_ff"]
        e = record.signals["error"][1:]  # thetabar - theta at t = 1..N
        u_next = u + self.gain * (self.ilc.update(u, e) - u)
        return {"u_ff": np.clip(u_next, self.u_min, self.u_max)}


class TendonTapIlc:
    name = "tendon_tap_ilc"
    metrics: ClassVar[dict[str, str]] = {
        **METRICS,
        "tracking_rms_rad": "RMS of the planned minus the measured joint angles, rad",
    }
    primary_metric = "terminal_error_rad"

    def __init__(self, model: IlqgTap, plant: TendonFinger, task: TapTask, ilc: IlcConfig, substeps: int):
        self.model, self.plant, self.task, self.cfg, self.substeps = model, plant, task, ilc, substeps
        model.prepare()
        self.plan: IlqgSolution = model.solution  # type: ignore[assignment]
        self.n_steps = task.n_steps(model.dt)
        A, B = model.finger.step_jacobians(self.plan.X[:-1], self.plan.U, model.dt)
        G = lifted_closed_loop(A, B, self.plan.K, ilc.feedback_gain)
        qe = np.full((self.n_steps, 3), ilc.error_weight)
        qe[-1] += ilc.terminal_weight
        self.learner = NormOptimalTapLearner(
            NormOptimalILC(G, qe.reshape(-1), ilc.input_weight), self.plan.U, plant.u_min, plant.u_max, ilc.gain
        )

    def run_trial(self, memory: Memory, k: int, rng: np.random.Generator) -> TrialRecord:
        u_ff = memory["u_ff"]
        if u_ff.shape != self.plan.U.shape:
            raise ConfigError("memory.u_ff", f"has shape {u_ff.shape}, the plan needs {self.plan.U.shape}")
        X, K, dt, g = self.plan.X, self.plan.K, self.model.dt, self.cfg.feedback_gain
        lo, hi = self.plant.u_min, self.plant.u_max

        def policy(t: float, x: np.ndarray) -> np.ndarray:
            i = round(t / dt)
            return np.clip(u_ff[i] + g * (x - X[i]) @ K[i].T, lo, hi)

        info: dict[str, Any] = {
            "controller": "ilqg+ilc",
            "dt": dt,
            "k": k,
            "moment_arm_scale": self.plant.params.moment_arm_scale,
        }
        t0 = time.perf_counter()
        try:
            res = simulate(self.plant, self.task.x0, policy, self.n_steps, dt, rng, self.substeps)
        except DivergenceError as e:
            return failed_record(str(e), info)
        info["trial_wall_s"] = time.perf_counter() - t0
        metrics = tap_metrics(res, self.task, self.model.cost, dt)
        track = X[:, :3] - res.X[:, 0, :3]
        metrics["tracking_rms_rad"] = float(np.sqrt(np.mean(track**2)))
        extra = {"error": track, "reference": X[:, :3], "feedforward": pad_last(u_ff)}
        return tap_record(res, self.task, metrics, info, extra)


def build(cfg: DictConfig) -> TendonTapIlc:
    params, task, sim = build_parts(cfg)
    mismatch = typed_section(cfg.get("plant"), PlantMismatch, "plant")
    ilc = typed_section(cfg.get("ilc"), IlcConfig, "ilc")
    section = cfg.get("controller")
    named_choice(section, "controller", ("ilqg",))  # tendon_tap_ilc plans with iLQG
    model = IlqgTap(typed_section(section, IlqgTapConfig, "controller"), TendonFinger(params), task)
    plant = TendonFinger(
        dataclasses.replace(params, moment_arm_scale=params.moment_arm_scale * mismatch.moment_arm_scale)
    )
    return TendonTapIlc(model, plant, task, ilc, sim.substeps)
