"""Experiment ``finger``: one velocity-controlled finger learning to track a quintic joint trajectory.

SPEC §1 eqs. 6–7, on the single direct-drive finger of :mod:`ilcframe.finger.rig`:

    u_k(t)       = kP e_k(t) + kD edot_k(t) + tau_k(t),   e_k = theta_d - theta_k   (PD feedback + feedforward)
    tau_{k+1}(t) = Q[ tau_k(t) + kLP e_k(t+1) + kLD (e_k(t+1) - e_k(t)) ],   tau_1 = 0

The learner is the law ``learner.name`` picks from :mod:`ilcframe.learning.registry` (``pd_type`` above by
default; ``p_type``; ``norm_optimal`` on :func:`~ilcframe.finger.model.lifted_closed_loop`, the model's PD loop),
given the plant model this experiment declares (:meth:`FingerExperiment.plant_model`).

The reference is rest-to-rest: hold, a quintic from theta_start to theta_end, hold. The PD loop alone leaves
an error from gravity, joint friction and a tip payload it does not know; the feedforward learns to cancel it.
The learner sees the encoder (quantised) angle, never the simulator's state; edot uses the desired and measured
joint rates. Metrics per trial: RMS and peak joint error, RMS command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from omegaconf import DictConfig

from ilcframe.experiment import check, typed_section
from ilcframe.finger.model import closed_loop_model, lifted_closed_loop, linearised_closed_loop
from ilcframe.finger.rig import FingerRigConfig, SingleFingerRig
from ilcframe.learning.learners import PDTypeConfig
from ilcframe.learning.registry import PlantModel, learner_config, learner_section, make_learner
from ilcframe.plant.contract import InputSpec, Observer, PlantOutput, run_split_trial
from ilcframe.signals import TrialRecord, time_grid
from ilcframe.trajectories import concatenate, hold, quintic


@dataclass(frozen=True)
class FingerTaskConfig:
    theta_start_deg: float = 20.0
    theta_end_deg: float = 110.0
    hold_before: float = 0.2  # s
    move_time: float = 1.2  # s
    hold_after: float = 0.6  # s

    def __post_init__(self) -> None:
        for name in ("hold_before", "move_time", "hold_after"):  # a trial is a few seconds of 1 ms physics steps
            value = getattr(self, name)
            check(0 < value <= 600, name, f"must be in (0, 600] s, got {value}")

    @property
    def duration(self) -> float:
        return self.hold_before + self.move_time + self.hold_after


@dataclass(frozen=True)
class PDGains:
    kP: float = 2.0  # N m / rad
    kD: float = 0.1  # N m s / rad

    def __post_init__(self) -> None:
        check(self.kP >= 0, "kP", f"feedback gain must be >= 0, got {self.kP}")
        check(self.kD >= 0, "kD", f"feedback gain must be >= 0, got {self.kD}")


@dataclass(frozen=True)
class FingerModelConfig:
    """What the controller and a model-based learner believe: no payload, no Coulomb friction, and gravity only
    through ``gravity_torque_Nm`` (m g l_c of the link, the torque -m g l_c cos(theta); 0: no gravity), which
    only the linearised model (:func:`~ilcframe.finger.model.linearised_closed_loop`) uses."""

    joint_inertia: float = 5e-3  # kg m^2
    viscous_friction: float = 0.05  # N m s / rad
    gravity_torque_Nm: float = 0.0  # believed m g l_c, N m

    def __post_init__(self) -> None:
        check(self.joint_inertia > 0, "joint_inertia", f"must be > 0, got {self.joint_inertia}")
        check(self.viscous_friction >= 0, "viscous_friction", f"must be >= 0, got {self.viscous_friction}")
        check(self.gravity_torque_Nm >= 0, "gravity_torque_Nm",
              f"must be >= 0 (m g l_c; the angle convention gives the sign), got {self.gravity_torque_Nm}")


#: the laws the finger's ``learner`` section offers to composition (any registered law can be named; another's
#: own keys are then added with ``+learner.<key>=``)
LEARNER_LAWS = ("pd_type", "p_type", "norm_optimal", "inverse_model", "steepest_descent", "constrained",
                "norm_optimal_ltv", "model_free")
#: the ``learner`` section's schema: ``name`` and the keys of :data:`LEARNER_LAWS`, each with its law's default
FingerLearnerSection = learner_section(LEARNER_LAWS, default="pd_type", cls_name="FingerLearnerSection",
                                       module=__name__)


@dataclass(frozen=True)
class FingerExperimentConfig:
    plant: FingerRigConfig = field(default_factory=FingerRigConfig)
    task: FingerTaskConfig = field(default_factory=FingerTaskConfig)
    controller: PDGains = field(default_factory=PDGains)
    learner: Any = field(default_factory=PDTypeConfig)  # the config dataclass of the law learner.name names
    model: FingerModelConfig = field(default_factory=FingerModelConfig)


METRICS = {
    "rms_joint_error_rad": "RMS joint tracking error over the trial, rad",
    "max_joint_error_rad": "peak absolute joint tracking error, rad",
    "rms_command_Nm": "RMS joint torque command, N m",
}


class FingerExperiment:
    name = "finger"
    metrics = METRICS
    primary_metric = "rms_joint_error_rad"

    def __init__(self, cfg: FingerExperimentConfig):
        self.cfg = cfg
        task, dt = cfg.task, cfg.plant.control_dt
        a, b = math.radians(task.theta_start_deg), math.radians(task.theta_end_deg)
        traj = concatenate([
            hold(a, 0.0, task.hold_before),
            quintic(a, b, task.hold_before, task.move_time),
            hold(b, task.hold_before + task.move_time, task.hold_after),
        ])
        self.t = time_grid(task.duration, dt)
        q, qd, _ = traj.evaluate(self.t)
        self.theta_d, self.omega_d = q[:, 0], qd[:, 0]
        self.learner_plant = self.plant_model()
        self.learner = make_learner(cfg.learner, self.learner_plant, "learner")
        self.plant = FingerPlant(cfg.plant, cfg.controller, self.t.size)

    def plant_model(self) -> PlantModel:
        """What a learner may know of the loop: N samples of one torque input at ``control_dt``; the lifted model G
        (N-1, N-1) of the believed PD loop without gravity (``model`` section), u_ff(0..N-2) -> theta(1..N-1)
        (shift 1), and its realisation; and G linearised along a trial's measured angle with the believed gravity
        torque (``linearised``). Each is computed only if the law asks for it."""
        m, g, dt, n = self.cfg.model, self.cfg.controller, self.cfg.plant.control_dt, self.t.size
        J, b, tau_g = m.joint_inertia, m.viscous_friction, m.gravity_torque_Nm
        return PlantModel(n_samples=n, n_inputs=1, dt=dt, shift=1, memory_key="feedforward", error_signal="error",
                          lifted=lambda: lifted_closed_loop(J, b, g.kP, g.kD, dt, n),
                          state_space=lambda: closed_loop_model(J, b, g.kP, g.kD, dt),
                          linearised=lambda theta: linearised_closed_loop(J, b, g.kP, g.kD, dt, tau_g, theta),
                          trajectory_signal="measured")

    def plant_inputs(self, memory, k: int) -> dict[str, np.ndarray]:
        """The reference and the learned feedforward trial k sends to the rig, each (N,)."""
        ff = np.ascontiguousarray(memory[self.learner_plant.memory_key][:, 0], dtype=float)
        return {"theta_desired": self.theta_d, "omega_desired": self.omega_d, "feedforward": ff}

    def run_trial(self, memory, k: int, rng: np.random.Generator) -> TrialRecord:
        return run_split_trial(self, memory, k, rng)

    def evaluate(self, memory, k: int, inputs, out: PlantOutput) -> TrialRecord:
        """Errors, metrics and the record from the rig's raw signals (each (N,))."""
        theta_d, ff = inputs["theta_desired"], inputs["feedforward"]
        meas, true, u, applied = (out.signals[n] for n in ("measured", "actual", "command", "applied_torque"))
        err = theta_d - meas
        true_err = theta_d - true
        finite = bool(np.all(np.isfinite(true_err)))
        metrics = {
            "rms_joint_error_rad": float(np.sqrt(np.mean(true_err**2))) if finite else math.inf,
            "max_joint_error_rad": float(np.max(np.abs(true_err))) if finite else math.inf,
            "rms_command_Nm": float(np.sqrt(np.mean(u**2))),
        }
        return TrialRecord(
            t=self.t,
            signals={
                "desired": theta_d[:, None], "actual": true[:, None], "measured": meas[:, None],
                "command": u[:, None], "applied_torque": applied[:, None], "feedforward": ff[:, None],
                "error": err[:, None],
            },
            metrics=metrics,
            info={"units": {"desired": "rad", "actual": "rad", "measured": "rad", "command": "N m",
                            "applied_torque": "N m", "feedforward": "N m", "error": "rad"},
                  "channel_names": {name: ["joint"] for name in ("desired", "actual", "measured", "command",
                                                            "applied_torque", "feedforward", "error")}},
        )


class FingerPlant:
    """The rig's side of a trial (ilcframe.plant contract): the PD loop of eq. 6 around the Pymunk finger, run
    on the rig's own controller, given the reference and the feedforward."""

    def __init__(self, rig: FingerRigConfig, gains: PDGains, n: int):
        self.rig, self.gains, self.n = rig, gains, n

    def input_specs(self) -> dict[str, InputSpec]:
        lim = self.rig.tau_limit
        return {"theta_desired": InputSpec((self.n,), unit="rad"), "omega_desired": InputSpec((self.n,), unit="rad/s"),
                "feedforward": InputSpec((self.n,), -lim, lim, "N m")}

    def check(self, inputs) -> None:
        """Nothing beyond the specs: the rig turns freely and saturates the total command itself."""

    def execute(self, inputs, k: int, rng: np.random.Generator, observe: Observer | None = None) -> PlantOutput:
        """Measured (encoder) and true angle, command and applied torque, each (N,)."""
        c, g, n = self.rig, self.gains, self.n
        theta_d, omega_d, ff = inputs["theta_desired"], inputs["omega_desired"], inputs["feedforward"]
        rig = SingleFingerRig(c, theta_d[0])
        noise = rng.normal(0.0, c.torque_noise_std, size=n) if c.torque_noise_std > 0 else np.zeros(n)
        meas, true, u, applied = (np.zeros(n) for _ in range(4))
        for i in range(n):
            meas[i], w = rig.encoder()
            true[i] = rig.true_state()[0]
            u[i] = g.kP * (theta_d[i] - meas[i]) + g.kD * (omega_d[i] - w) + ff[i]
            if i < n - 1:
                applied[i] = rig.step(u[i], noise[i])
            if observe is not None:
                observe(i * c.control_dt, {"desired": theta_d[i:i + 1], "measured": meas[i:i + 1],
                                           "command": u[i:i + 1]})
        applied[-1] = applied[-2]
        return PlantOutput({"measured": meas, "actual": true, "command": u, "applied_torque": applied})


def build(cfg: DictConfig) -> FingerExperiment:
    keys = ("plant", "task", "controller", "learner", "model")
    sections = {key: cfg.get(key) for key in keys if cfg.get(key) is not None}
    return FingerExperiment(_typed(sections))


def _typed(sections: dict) -> FingerExperimentConfig:
    # Validate each section separately so an error names the user's key (e.g. learner.kLP), not a wrapper.
    return FingerExperimentConfig(
        plant=typed_section(sections.get("plant"), FingerRigConfig, "plant"),
        task=typed_section(sections.get("task"), FingerTaskConfig, "task"),
        controller=typed_section(sections.get("controller"), PDGains, "controller"),
        learner=learner_config(sections.get("learner"), "learner", FingerLearnerSection, default="pd_type"),
        model=typed_section(sections.get("model"), FingerModelConfig, "model"),
    )
