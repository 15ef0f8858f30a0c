"""Experiment ``demo_oscillator``: a mass-spring-damper tracking a smooth reference, learned over trials.

    m x'' + c x' + k x = f,   f_k(t) = kP (r(t) - x_k(t)) + u_k(t)          (P feedback + feedforward)
    u_{k+1} = Q[ u_k + kLP e_k(t+1) + kLD (e_k(t+1) - e_k(t)) ]              (PD-type ILC by default)

integrated exactly per sample (zero-order hold, scipy's matrix exponential). The learning law is the one
``learner.name`` names in ilcframe's learner registry (``pd_type``, ``p_type``, ``norm_optimal``, ``constrained``,
``inverse_model``, ..., or a law another package offers); the experiment declares its plant model, the lifted
closed loop included, so a model-based law can be chosen too. Everything it needs from ilcframe is public API: the
experiment contract, typed config sections, the time grid, the learner registry.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig
from scipy.linalg import expm

from ilcframe.experiment import check, typed_section
from ilcframe.learning.learners import PDTypeConfig
from ilcframe.learning.lifted import lifted_matrix
from ilcframe.learning.registry import PlantModel, learner_config, make_learner
from ilcframe.signals import TrialRecord, time_grid
from ilcframe.trajectories import concatenate, hold, quintic


@dataclass(frozen=True)
class OscillatorConfig:
    mass_kg: float = 0.5
    stiffness_N_per_m: float = 20.0
    damping_Ns_per_m: float = 1.0
    noise_N: float = 0.0
    dt_s: float = 0.005

    def __post_init__(self) -> None:
        for name in ("mass_kg", "stiffness_N_per_m", "dt_s"):
            check(getattr(self, name) > 0, name, f"must be > 0, got {getattr(self, name)}")
        check(self.damping_Ns_per_m >= 0 and self.noise_N >= 0, "damping_Ns_per_m", "must be >= 0")


@dataclass(frozen=True)
class PGain:
    kP_N_per_m: float = 40.0


@dataclass(frozen=True)
class DemoConfig:
    plant: OscillatorConfig = field(default_factory=OscillatorConfig)
    controller: PGain = field(default_factory=PGain)
    learner: Any = field(default_factory=PDTypeConfig)  # the config of the law learner.name names


class DemoOscillator:
    name: ClassVar[str] = "demo_oscillator"
    metrics: ClassVar[dict[str, str]] = {"rms_error_m": "RMS position error, m", "max_error_m": "peak error, m"}
    primary_metric: ClassVar[str] = "rms_error_m"

    def __init__(self, cfg: DemoConfig):
        self.cfg = cfg
        p = cfg.plant
        self.t = time_grid(2.0, p.dt_s)
        traj = concatenate([hold(0.0, 0.0, 0.2), quintic(0.0, 0.05, 0.2, 1.2), hold(0.05, 1.4, 0.6)])
        self.r = traj.evaluate(self.t)[0][:, 0]
        a = np.array([[0.0, 1.0], [-p.stiffness_N_per_m / p.mass_kg, -p.damping_Ns_per_m / p.mass_kg]])
        b = np.array([[0.0], [1.0 / p.mass_kg]])
        m = expm(np.block([[a, b], [np.zeros((1, 3))]]) * p.dt_s)
        self.Ad, self.Bd = m[:2, :2], m[:2, 2]
        self.learner = make_learner(cfg.learner, self.plant_model(), "learner")

    def plant_model(self) -> PlantModel:
        """N samples of one force input; lifted model G (N-1, N-1) of the P loop, u(0..N-2) -> x(1..N-1)."""
        kP, n = self.cfg.controller.kP_N_per_m, self.t.size
        c = np.array([[1.0, 0.0]])
        a_cl = self.Ad - kP * np.outer(self.Bd, c[0])  # x+ = Ad x + Bd (kP (r - x0) + u)
        return PlantModel(n_samples=n, n_inputs=1, dt=self.cfg.plant.dt_s, shift=1,
                          lifted=lambda: lifted_matrix(a_cl, self.Bd[:, None], c, None, n - 1, relative_degree_shift=1))

    def run_trial(self, memory, k: int, rng: np.random.Generator) -> TrialRecord:
        u = memory["feedforward"][:, 0]
        x = np.zeros(2)
        pos, force = np.empty(self.t.size), np.empty(self.t.size)
        for i in range(self.t.size):
            pos[i] = x[0]
            force[i] = self.cfg.controller.kP_N_per_m * (self.r[i] - x[0]) + u[i]
            x = self.Ad @ x + self.Bd * (force[i] + self.cfg.plant.noise_N * rng.standard_normal())
        e = self.r - pos
        return TrialRecord(
            t=self.t,
            signals={"desired": self.r[:, None], "actual": pos[:, None], "command": force[:, None],
                     "feedforward": u[:, None], "error": e[:, None]},
            metrics={"rms_error_m": float(np.sqrt(np.mean(e**2))), "max_error_m": float(np.max(np.abs(e)))},
            info={"units": {"desired": "m", "actual": "m", "command": "N", "feedforward": "N", "error": "m"}},
        )


def build(cfg: DictConfig) -> DemoOscillator:
    return DemoOscillator(DemoConfig(
        plant=typed_section(cfg.get("plant"), OscillatorConfig, "plant"),
        controller=typed_section(cfg.get("controller"), PGain, "controller"),
        learner=learner_config(cfg.get("learner"), "learner", default="pd_type"),
    ))
