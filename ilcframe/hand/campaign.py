"""Experiment ``hand_ilc``: the five-finger hand repeating its grasp motion, with PD-type ILC on the joint torques.

Every trial runs the SPEC §2 task (all joints from rest at q = 0, cubic fingertip paths over 0–20 s) on a plant that
differs from the controllers' model (by default link masses +30 % and unmodelled viscous joint friction, set in
``hand.plant``). Each finger is driven by its feedback controller (``controller.name``: the feedback-linearised LQ
or the computed-torque PID of :mod:`ilcframe.hand.runs`) plus a learned feedforward torque u_k(t):

    tau_k(t)   = tau_fb(t) + u_k(t)
    u_{k+1}(t) = Q[ u_k(t) + L(t) ( kLP e_k(t+1) + kLD (e_k(t+1) - e_k(t)) ) ],     u_1 = 0     (SPEC eq. 7 form)

for every finger, with e_k = q_d - q sampled every ``hand.dt`` (e_k(t+1) at the last sample is held at e_k(N)),
Q an optional zero-phase Butterworth low-pass (``learner.q_filter_cutoff_hz``; null: identity) and the gain matrix
L(t) (``learner.gain_matrix``):

- ``inertia`` (default): L(t) = M(q_d(t)), the model's inertia along the reference, so kLP, kLD are in 1/s^2.
  The fingers' inverse inertia matrices have eigenvalues spread over a factor 100–250 (e.g. the index: 3e3 to
  7e5 1/(kg m^2)), so one scalar torque gain per joint cannot be both stable for the stiff direction and useful
  for the soft one; weighting by M makes the learning loop M M_true^-1 x (feedback closed loop) ~ decoupled.
- ``identity``: L = I, SPEC eq. 7 literally, kLP, kLD in N m/rad.

With L = M, choosing kLD = kLP / (p dt) puts the learning filter's zero on the slow closed-loop pole -p of the LQ
loop (p ~ 20 1/s at alpha = 10): defaults kLP = 400, kLD = 2000 at dt = 0.01 s.
The memory is the feedforward table ``feedforward`` (N, 14): columns ordered thumb q1, q2, index q1..q3, ...
The plant is deterministic, so the trial's rng is not used.

Metric ``total_error_E`` = sum over fingers of SPEC eq. 22's E (rad^2 s); the target is E at trial 10 <= 20 % of
trial 1's.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from omegaconf import DictConfig
from scipy.signal import butter, filtfilt

from ilcframe.errors import ConfigError
from ilcframe.experiment import Memory, check, typed_section
from ilcframe.hand.config import ControllerConfig, load_controller, load_hand
from ilcframe.hand.model import Hand
from ilcframe.hand.reference import hand_references
from ilcframe.hand.runs import make_controller, make_plant, output_grid, run_finger
from ilcframe.hand.signal import UniformSignal
from ilcframe.signals import TrialRecord

log = logging.getLogger(__name__)


GAIN_MATRICES = ("inertia", "identity")


@dataclass
class HandLearnerConfig:
    """The ``learner:`` section: PD-type ILC gains, their gain matrix and the optional Q-filter."""

    name: str = "pd_type"
    gain_matrix: str = "inertia"  # inertia | identity (module docstring)
    kLP: float = 400.0
    kLD: float = 2000.0
    q_filter_cutoff_hz: float | None = None
    q_filter_order: int = 2

    def __post_init__(self) -> None:
        check(self.name == "pd_type", "name", f"unknown {self.name!r}", "pd_type")
        check(self.gain_matrix in GAIN_MATRICES, "gain_matrix", repr(self.gain_matrix), ", ".join(GAIN_MATRICES))
        check(self.kLP >= 0, "kLP", f"must be >= 0, got {self.kLP}")
        check(self.kLD >= 0, "kLD", f"must be >= 0, got {self.kLD}")
        check(self.q_filter_cutoff_hz is None or self.q_filter_cutoff_hz > 0, "q_filter_cutoff_hz", "must be > 0")
        check(1 <= self.q_filter_order <= 8, "q_filter_order", f"got {self.q_filter_order}", "1..8")


def pd_type_update(u: np.ndarray, e: np.ndarray, kLP: float, kLD: float, gain: np.ndarray | None = None) -> np.ndarray:
    """u_{k+1}(t) = u_k(t) + L(t) [kLP e(t+1) + kLD (e(t+1) - e(t))]; u, e (N, m), gain L (N, m, m) or None (I).

    e(N) := e(N-1) at the last sample.
    """
    e_next = np.concatenate([e[1:], e[-1:]], axis=0)
    step = kLP * e_next + kLD * (e_next - e)
    if gain is not None:
        step = np.einsum("tij,tj->ti", gain, step)
    return u + step


class HandILCLearner:
    """PD-type ILC on the (N, m) feedforward table; ``update`` is a pure function of its arguments.

    gain: the (N, m, m) gain matrix L(t) (block-diagonal over fingers), or None for L = I.
    """

    def __init__(self, cfg: HandLearnerConfig, n_samples: int, n_dof: int, dt: float, gain: np.ndarray | None):
        self.cfg = cfg
        self.shape = (n_samples, n_dof)
        self.gain = gain
        self._filter = None
        if cfg.q_filter_cutoff_hz is not None:
            nyq = 0.5 / dt
            if cfg.q_filter_cutoff_hz >= nyq:
                raise ConfigError(
                    "learner.q_filter_cutoff_hz", f"{cfg.q_filter_cutoff_hz} Hz is not below Nyquist ({nyq:g} Hz)"
                )
            self._filter = butter(cfg.q_filter_order, cfg.q_filter_cutoff_hz / nyq)

    def initial(self) -> Memory:
        return {"feedforward": np.zeros(self.shape)}

    def update(self, memory: Memory, record: TrialRecord, k: int) -> Memory:
        u = np.asarray(memory["feedforward"], float)
        e = np.asarray(record.signals["error"], float)
        if u.shape != self.shape or e.shape != self.shape:
            raise ValueError(f"hand_ilc: feedforward {u.shape} / error {e.shape} must both be {self.shape}")
        nxt = pd_type_update(u, e, self.cfg.kLP, self.cfg.kLD, self.gain)
        if self._filter is not None:
            nxt = filtfilt(*self._filter, nxt, axis=0)
        return {"feedforward": nxt}


class HandILCExperiment:
    name = "hand_ilc"
    primary_metric = "total_error_E"

    def __init__(self, hand: Hand, controller_cfg: ControllerConfig, learner_cfg: HandLearnerConfig):
        self.hand = hand
        self.controller_cfg = controller_cfg
        self.refs = hand_references(self.hand)
        self.t = output_grid(self.hand)
        self.controllers = {
            name: make_controller(self.controller_cfg, f, self.refs[name]) for name, f in self.hand.fingers.items()
        }
        self.plants = {name: make_plant(f, self.hand.plant) for name, f in self.hand.fingers.items()}
        self.columns: dict[str, slice] = {}
        start = 0
        for name, f in self.hand.fingers.items():
            self.columns[name] = slice(start, start + f.n)
            start += f.n
        self.joint_names = [f"{name}.q{i + 1}" for name, f in self.hand.fingers.items() for i in range(f.n)]
        gain = self._inertia_gain(start) if learner_cfg.gain_matrix == "inertia" else None
        self.learner = HandILCLearner(learner_cfg, self.t.size, start, self.hand.dt, gain)
        self.metrics = {
            "total_error_E": "sum over fingers of SPEC eq. 22's E = sum_i int e_i^2 dt, rad^2 s",
            "rms_joint_error_rad": "RMS joint tracking error over all joints and samples, rad",
            "max_abs_error_rad": "largest absolute joint tracking error, rad",
            "max_abs_feedforward_nm": "largest absolute learned feedforward torque, N m",
            **{f"E_{name}": f"SPEC eq. 22's E of the {name}, rad^2 s" for name in self.hand.fingers},
        }

    def _inertia_gain(self, n_dof: int) -> np.ndarray:
        """Block-diagonal M(q_d(t)) of the nominal model on the output grid, (N, n_dof, n_dof)."""
        gain = np.zeros((self.t.size, n_dof, n_dof))
        for name, finger in self.hand.fingers.items():
            cols = self.columns[name]
            q_des = self.refs[name].signal().sample(self.t)[:, : finger.n]
            gain[:, cols, cols] = finger.chain().mass_matrix(q_des)
        return gain

    def run_trial(self, memory: Memory, k: int, rng: np.random.Generator) -> TrialRecord:
        ff = np.asarray(memory["feedforward"], float)
        if ff.shape != self.learner.shape:
            raise ValueError(f"hand_ilc trial {k}: feedforward has shape {ff.shape}, expected {self.learner.shape}")
        n_all = ff.shape[1]
        desired, actual, torque = (np.zeros((self.t.size, n_all)) for _ in range(3))
        per_finger = {}
        for name, finger in self.hand.fingers.items():
            cols = self.columns[name]
            signal = UniformSignal(self.t[0], self.hand.dt, ff[:, cols])
            law = self.controllers[name].law(signal)
            run = run_finger(finger, self.refs[name], law, self.plants[name], self.t, self.hand.sim)
            desired[:, cols], actual[:, cols], torque[:, cols] = run.q_des, run.q, run.tau
            per_finger[name] = run.E
        error = desired - actual
        metrics = {
            "total_error_E": sum(per_finger.values()),
            "rms_joint_error_rad": float(np.sqrt(np.mean(error**2))),
            "max_abs_error_rad": float(np.max(np.abs(error))),
            "max_abs_feedforward_nm": float(np.max(np.abs(ff))),
            **{f"E_{name}": e for name, e in per_finger.items()},
        }
        log.info("hand_ilc trial %d: E = %.5g", k, metrics["total_error_E"])
        signals = {"desired": desired, "actual": actual, "error": error, "torque": torque, "feedforward": ff}
        return TrialRecord(
            t=self.t,
            signals=signals,
            metrics=metrics,
            info={
                "channel_names": {name: self.joint_names for name in signals},
                "units": {"desired": "rad", "actual": "rad", "error": "rad", "torque": "N m", "feedforward": "N m"},
                "controller": self.controller_cfg.name,
            },
        )


def build(cfg: DictConfig) -> HandILCExperiment:
    """Every section validated first (an error names its key), then the experiment built from the typed parts."""
    return HandILCExperiment(load_hand(cfg.get("hand")), load_controller(cfg.get("controller")),
                             typed_section(cfg.get("learner"), HandLearnerConfig, "learner"))
