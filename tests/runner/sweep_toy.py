"""A cheap experiment for the sweep tests: P-type ILC on a lifted first-order plant (no simulator to build).

Plant: x_{t+1} = a x_t + b u_t, y_t = x_t, N samples, so y = G u with G lower triangular, G[i, j] = b a^(i-j-1)
(i > j). Learner: u_{k+1} = u_k + gain * e_k shifted by one sample (e_k = r - y_k - v_k, v_k the trial's
measurement noise), which converges monotonically for 0 < gain b < 2. Metric: rms_error of e_k. Registered
in-process as ``sweep_toy``; ``sweep_toy_cli.py`` runs the CLI with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.errors import ConfigError
from ilcframe.experiment import register_experiment
from ilcframe.signals import TrialRecord

N = 40


@dataclass(frozen=True)
class ToyLearner:
    gain: float

    def initial(self):
        return {"u": np.zeros(N)}

    def update(self, memory, record, k):
        e = record.signals["error"]
        return {"u": memory["u"] + self.gain * np.concatenate([e[1:], [0.0]])}


@dataclass
class ToyExperiment:
    learner: ToyLearner
    a: float = 0.2
    b: float = 1.0
    noise: float = 1e-4
    name: str = "sweep_toy"
    primary_metric: str = "rms_error"

    def __post_init__(self):
        self.metrics = {"rms_error": "RMS tracking error, 1"}
        self.r = np.sin(np.linspace(0.0, np.pi, N))

    def run_trial(self, memory, k, rng):
        u, x, y = memory["u"], 0.0, np.zeros(N)
        for t in range(N):
            y[t] = x
            x = self.a * x + self.b * u[t]
        e = self.r - y - self.noise * rng.standard_normal(N)
        return TrialRecord(t=np.arange(N) * 0.01, signals={"error": e, "command": u},
                           metrics={"rms_error": float(np.sqrt(np.mean(e**2)))})


@register_experiment("sweep_toy")
def build(cfg):
    gain = float(cfg.learner.gain)
    if gain < 0:
        raise ConfigError("learner.gain", f"must be >= 0, got {gain}", ">= 0")
    return ToyExperiment(ToyLearner(gain))
