"""Experiment ``hand_ilc``: the five-finger hand repeating its grasp motion, with ILC on the joint torques.

Every trial runs the SPEC §2 task (all joints from rest at q = 0, cubic fingertip paths over 0–20 s) on a plant that
differs from the controllers' model (by default link masses +30 % and unmodelled viscous joint friction, set in
``hand.plant``). Each finger is driven by its feedback controller (``controller.name``: the feedback-linearised LQ
or the computed-torque PID of :mod:`ilcframe.hand.runs`) plus a learned feedforward torque u_k(t):

    tau_k(t) = tau_fb(t) + u_k(t),     u_1 = 0

The learner is the law ``learner.name`` picks from :mod:`ilcframe.learning.registry`, given the plant model this
experiment declares (:meth:`HandILCExperiment.plant_model`): N samples (the output grid, every ``hand.dt``) of
m torque channels (the active fingers' joints, ``hand.active``), shift 1, the lifted model G of the loop the
controllers believe in (:mod:`ilcframe.hand.ilc_model`) along the reference, the same along a recorded joint path
(``linearised``, of the record's ``actual``), and the model's inertia M(q_d(t)) along the reference. The section's
schema offers (:data:`LEARNER_LAWS`):

- ``pd_type_inertia`` (default; :mod:`ilcframe.hand.ilc_model`), keys gain_matrix, kLP, kLD, q_filter_cutoff_hz,
  q_filter_order:

      u_{k+1}(t) = Q[ u_k(t) + L(t) ( kLP e_k(t+1) + kLD (e_k(t+1) - e_k(t)) ) ]     (SPEC eq. 7 form)

  with L(t) = M(q_d(t)) (``gain_matrix: inertia``, kLP, kLD in 1/s^2) or L = I (``identity``, N m/rad). The
  fingers' inverse inertia matrices have eigenvalues spread over a factor 100–250 (e.g. the index: 3e3 to 7e5
  1/(kg m^2)), so one scalar torque gain per joint cannot be both stable for the stiff direction and useful for
  the soft one; weighting by M makes the learning loop M M_true^-1 x (feedback closed loop) ~ decoupled. With
  L = M, kLD = kLP / (p dt) puts the learning filter's zero on the slow closed-loop pole -p of the LQ loop
  (p ~ 20 1/s at alpha = 10): defaults kLP = 400, kLD = 2000 at dt = 0.01 s.
- ``norm_optimal`` (qe, s, q_filter), ``inverse_model`` (gamma, regularisation, q_filter), ``steepest_descent``
  (step_scale, fixed_step, q_filter), ``constrained`` (qe, s, u_min, u_max, rate_max; the dense QP here, about
  1 s an update for the index over 5 s) and ``norm_optimal_ltv`` (qe, s, refresh_every, q_filter; G along the
  recorded path): the lifted laws of :mod:`ilcframe.learning.learners`, :mod:`ilcframe.learning.lifted_laws` and
  :mod:`ilcframe.learning.linearised`, with their own defaults. G is dense, ((N-1) m)^2 floats: 288 MB
  for the index alone at the default 20 s / 10 ms (built in about 1 s; norm_optimal's and inverse_model's
  factorisations then take tens of seconds), beyond :data:`~ilcframe.hand.ilc_model.MAX_LIFTED_BYTES` for all
  five fingers (then name fewer fingers or a longer ``hand.dt``). The initial error (q(0) = 0 != q_d(0)) cannot
  be learnt away with a feedforward of sensible size; norm_optimal's default s = 1e-4 chases it (~10 N m after
  one trial) and diverges, s of about 1000 1/(N m)^2 keeps its steps to the learnable part.

Any other registered law may be named too (``p_type``, ``pd_type``: L = I, their kLP, kLD are this section's,
400 and 2000 unless set, in N m/rad here; their defaults differ from pd_type_inertia's, so the schema leaves
them out). A key of a law other than the named one is refused naming the key.

The memory is the feedforward table ``feedforward`` (N, m): columns ordered thumb q1, q2, index q1..q3, ...
The error is e_k = q_d - q on the output grid (``error``). The plant is deterministic, so the trial's rng is not
used.

Metric ``total_error_E`` = sum over fingers of SPEC eq. 22's E (rad^2 s); the target is E at trial 10 <= 20 % of
trial 1's.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from omegaconf import DictConfig

from ilcframe.experiment import Memory
from ilcframe.hand.config import ControllerConfig, load_controller, load_hand
from ilcframe.hand.ilc_model import (
    HandPlantModel,
    believed_loop,
    check_lifted_size,
    fill_lifted,
    interpolation_weights,
    interval_maps,
    substeps_for,
)
from ilcframe.hand.model import Hand
from ilcframe.hand.reference import hand_references
from ilcframe.hand.runs import make_controller, make_plant, output_grid, run_finger
from ilcframe.hand.signal import UniformSignal
from ilcframe.learning.registry import learner_config, learner_section, make_learner
from ilcframe.signals import TrialRecord

log = logging.getLogger(__name__)

#: the laws the ``learner`` section offers to composition (any registered law can be named; another's own keys
#: are then added with ``+learner.<key>=``)
LEARNER_LAWS = ("pd_type_inertia", "norm_optimal", "inverse_model", "steepest_descent", "constrained",
                "norm_optimal_ltv")
#: the ``learner`` section's schema: ``name`` and the keys of :data:`LEARNER_LAWS`, each with its law's default
HandLearnerSection = learner_section(LEARNER_LAWS, default="pd_type_inertia", cls_name="HandLearnerSection",
                                     module=__name__)


class HandILCExperiment:
    name = "hand_ilc"
    primary_metric = "total_error_E"

    def __init__(self, hand: Hand, controller_cfg: ControllerConfig, learner_cfg: Any):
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
        self.n_dof = start
        self.joint_names = [f"{name}.q{i + 1}" for name, f in self.hand.fingers.items() for i in range(f.n)]
        self.learner_plant = self.plant_model()
        self.learner = make_learner(learner_cfg, self.learner_plant, "learner")
        self.metrics = {
            "total_error_E": "sum over fingers of SPEC eq. 22's E = sum_i int e_i^2 dt, rad^2 s",
            "rms_joint_error_rad": "RMS joint tracking error over all joints and samples, rad",
            "max_abs_error_rad": "largest absolute joint tracking error, rad",
            "max_abs_feedforward_nm": "largest absolute learned feedforward torque, N m",
            **{f"E_{name}": f"SPEC eq. 22's E of the {name}, rad^2 s" for name in self.hand.fingers},
        }

    def plant_model(self) -> HandPlantModel:
        """What a learner may know of the loop: N samples of m = n_dof feedforward torques at ``hand.dt``, shift 1,
        memory ``feedforward``, error ``error``; the lifted model G ((N-1) m, (N-1) m) of the believed loop along
        the reference and, as ``linearised``, along the record's ``actual`` joint path (:meth:`lifted_model`), and
        the inertia table M(q_d(t)) (N, m, m); each computed only when a law asks for it."""
        return HandPlantModel(n_samples=self.t.size, n_inputs=self.n_dof, dt=self.hand.dt, shift=1,
                              memory_key="feedforward", error_signal="error", lifted=self.lifted_model,
                              linearised=self.lifted_model, trajectory_signal="actual", inertia=self._inertia_gain)

    def lifted_model(self, q: np.ndarray | None = None) -> np.ndarray:
        """G ((N-1) m, (N-1) m): u(0 .. N-2) -> q(1 .. N-1) of the loop the controllers believe in, with M(q)^-1
        taken along the reference (``q`` None) or along the joint path ``q`` (N, m) on the output grid, read
        between samples as the feedforward is (:mod:`ilcframe.hand.ilc_model`). ConfigError naming
        ``learner.name`` when G would be larger than :data:`~ilcframe.hand.ilc_model.MAX_LIFTED_BYTES`."""
        n, m, dt = self.t.size, self.n_dof, self.hand.dt
        check_lifted_size(n, m)
        if q is not None:
            q = np.asarray(q, float)
            if q.shape != (n, m):
                raise ValueError(f"hand_ilc: a joint path for the lifted model must be {(n, m)}, got {q.shape}")
        G = np.zeros(((n - 1) * m, (n - 1) * m))
        weights = interpolation_weights(n)
        for name, finger in self.hand.fingers.items():
            cols = self.columns[name]
            loop = believed_loop(self.controllers[name])
            if q is None:
                path = _joint_path(self.refs[name].signal(), finger.n)
            else:
                path = UniformSignal(self.t[0], dt, q[:, cols]).sample
            phi, gamma = interval_maps(loop, self.t, path, substeps_for(loop, dt, self.hand.reference_dt))
            fill_lifted(G, loop, cols, m, phi, gamma, weights)
        return G

    def _inertia_gain(self) -> np.ndarray:
        """Block-diagonal M(q_d(t)) of the nominal model on the output grid, (N, n_dof, n_dof)."""
        gain = np.zeros((self.t.size, self.n_dof, self.n_dof))
        for name, finger in self.hand.fingers.items():
            cols = self.columns[name]
            q_des = self.refs[name].signal().sample(self.t)[:, : finger.n]
            gain[:, cols, cols] = finger.chain().mass_matrix(q_des)
        return gain

    def run_trial(self, memory: Memory, k: int, rng: np.random.Generator) -> TrialRecord:
        ff = np.asarray(memory[self.learner_plant.memory_key], float)
        if ff.shape != self.learner_plant.shape:
            raise ValueError(f"hand_ilc trial {k}: feedforward has shape {ff.shape}, expected "
                             f"{self.learner_plant.shape}")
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


def _joint_path(reference: UniformSignal, n: int):
    """times (K,) -> q_d (K, n) from a finger's reference signal [q_d, qd_d, qdd_d]."""
    return lambda times: reference.sample(times)[:, :n]


def build(cfg: DictConfig) -> HandILCExperiment:
    """Every section validated first (an error names its key), then the experiment built from the typed parts."""
    return HandILCExperiment(load_hand(cfg.get("hand")), load_controller(cfg.get("controller")),
                             learner_config(cfg.get("learner"), "learner", HandLearnerSection,
                                            default="pd_type_inertia"))
