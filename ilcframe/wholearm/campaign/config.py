"""Config schemas of the whole-arm ILC campaign (SPEC §1 "Iterative learning control", seed 001 Sections IV-V).

Sections of ``conf/experiment/wholearm_*.yaml`` beside the shared ``rig``, ``object``, ``camera``, ``markers``
(and the planner's ``task`` / ``planner``) groups:

- ``learner``  the combined learner: PD-type ILC for the velocity finger (eq. 7: kLP, kLD, optional Q-filter) and
  the optimisation-based ILC for the torque finger (eqs. 8-9: kLT, eps_J, W, Q-filter, the Adams-Moulton
  smoothing of the secant, how the constant torque of dynamic parts is learned, whether caging parts learn);
- ``controller`` eq. 6's feedback gains of the velocity-controlled finger on the trial rig;
- ``mismatch`` how the rig the trials run on differs from the planner's model (object mass and centre of mass,
  plate tilt, joint friction, motor torque constants, marker placement);
- ``trial``    the trial loop: control period, encoder resolution, in-loop camera rate, goal tolerance, logging;
- ``faults``   what counts as a dropped / ejected object, and an optional injected fault (for tests and demos).

Angles in degrees say so in the key (``tilt_offset_deg``, ``goal_tol_orientation_deg``); everything else is SI.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ilcframe.experiment import check
from ilcframe.learning.gradient import SMOOTHERS

DYNAMIC_COSTS = ("window_mean", "window_end")


def _is_number(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


SECANT_MEMORIES = ("last_distinct", "last_two")
#: how a dynamic push and its quasi-static lead are learned (WholeArmLearnerConfig.push_constant)
PUSH_CONSTANTS = ("merged", "split")


@dataclass(frozen=True)
class LowPassConfig:
    """Zero-phase Butterworth Q-filter (``ilcframe.learning.qfilter``); ``cutoff_hz: null`` switches it off."""

    cutoff_hz: float | None = 5.0
    order: int = 2

    def __post_init__(self) -> None:
        check(self.cutoff_hz is None or self.cutoff_hz > 0, "cutoff_hz", f"must be > 0 or null, got {self.cutoff_hz}")
        check(1 <= self.order <= 8, "order", f"must be 1..8, got {self.order}")


@dataclass(frozen=True)
class WholeArmLearnerConfig:
    """The combined learner (module docstring of :mod:`ilcframe.wholearm.campaign.learner`)."""

    #: eq. 7 learning gains of the velocity-controlled finger (N m / rad)
    kLP: float = 0.5
    kLD: float = 1.0
    #: Q-filter on the velocity finger's updated feedforward (the paper has none in eq. 7; null = none)
    velocity_q_filter: LowPassConfig = field(default_factory=lambda: LowPassConfig(cutoff_hz=None))
    #: eq. 9 step length (dimensionless: DJ and Dtau are normalised by trial 1)
    kLT: float = 0.13
    #: eq. 9: no update at t where |DJ_k(t)| <= eps_J (DJ is relative to J_1(t))
    eps_J: float = 1e-3
    #: 0: eq. 8's one-step cost J(t) = 1/2 e(t+1)^T W e(t+1) (the paper); > 0: J(t) averaged over [t, t + H),
    #: so a torque is charged with the error it causes later (a push too weak now drops the object a second later)
    cost_horizon_s: float = 0.0
    #: eq. 8 weighting W = diag(W_diag) on e_O = (x, y, theta) error: 1/m^2, 1/m^2, 1/rad^2
    W_diag: list[float] = field(default_factory=lambda: [1.0, 1.0, 2.5e-3])
    #: Q[.] of eq. 9: zero-phase low-pass on the torque step, applied per quasi-static segment
    torque_q_filter: LowPassConfig = field(default_factory=lambda: LowPassConfig(cutoff_hz=2.0))
    #: the paper's "Adams-Moulton schemes" for the secant quotient (ilcframe.learning.gradient)
    smoothing: str = "trapezoidal"
    #: the secant normalisers' floor, relative to the largest |tau_1| / |J_1| (ilcframe.learning.gradient)
    rel_floor: float = 1e-3
    #: no secant at t where the torque changed by less than this relative to |tau_1(t)| (|Dtau_k(t)| <= eps_tau):
    #: a cost change over a tiny torque change is mostly the other learner's doing, and the quotient explodes
    eps_tau: float = 1e-12
    #: trust region: |tau_k+1(t) - tau_k(t)| <= max_step_Nm (null: none; the paper has none)
    max_step_Nm: float | None = None
    #: cost of a constant-torque (dynamic) window: mean of J over the window and ``dynamic_cost_lag_s`` after
    #: it ("window_mean"), or J at the window's end + lag ("window_end")
    dynamic_cost: str = "window_mean"
    dynamic_cost_lag_s: float = 0.3
    #: the paper learns in quasi-static and dynamic parts, not in caging parts (the torque stays as planned)
    learn_caging: bool = False
    #: the secant's older point: "last_two" = trial k-1 always (the paper's literal text: a sample whose update
    #: was refused once has Dtau = 0 and never updates again); "last_distinct" = the latest trial whose torque
    #: at t differs from trial k's (the sample can learn again when its cost changes)
    secant_memory: str = "last_distinct"
    #: "merged": the dynamic push and the quasi-static lead before it are one learned constant (refused if any
    #: sample of either refuses it); "split": two constants, the lead bound by its quasi-static range, the push
    #: only at the samples where the plan's own push obeys the dynamic rule (outside a known range)
    push_constant: str = "merged"

    def __post_init__(self) -> None:
        check(self.kLP >= 0, "kLP", f"learning gain must be >= 0, got {self.kLP}")
        check(self.kLD >= 0, "kLD", f"learning gain must be >= 0, got {self.kLD}")
        check(self.kLT > 0, "kLT", f"step length must be > 0, got {self.kLT}")
        check(self.eps_J >= 0, "eps_J", f"must be >= 0, got {self.eps_J}")
        check(self.cost_horizon_s >= 0, "cost_horizon_s", f"must be >= 0 s, got {self.cost_horizon_s}")
        check(
            len(self.W_diag) == 3 and all(w > 0 for w in self.W_diag),
            "W_diag",
            f"needs three positive weights (x, y, theta), got {list(self.W_diag)}",
            "W positive definite",
        )
        check(self.smoothing in SMOOTHERS, "smoothing", repr(self.smoothing), ", ".join(sorted(SMOOTHERS)))
        check(0 < self.rel_floor < 1, "rel_floor", f"must be in (0, 1), got {self.rel_floor}")
        check(self.eps_tau >= 0, "eps_tau", f"must be >= 0, got {self.eps_tau}")
        check(self.max_step_Nm is None or self.max_step_Nm > 0, "max_step_Nm", "must be > 0 or null")
        check(self.dynamic_cost in DYNAMIC_COSTS, "dynamic_cost", repr(self.dynamic_cost), ", ".join(DYNAMIC_COSTS))
        check(self.dynamic_cost_lag_s >= 0, "dynamic_cost_lag_s", "must be >= 0")
        check(
            self.secant_memory in SECANT_MEMORIES, "secant_memory", repr(self.secant_memory), ", ".join(SECANT_MEMORIES)
        )
        check(
            self.push_constant in PUSH_CONSTANTS, "push_constant", repr(self.push_constant), ", ".join(PUSH_CONSTANTS)
        )


@dataclass(frozen=True)
class ControllerConfig:
    """Eq. 6's PD feedback of the velocity-controlled finger on the trial rig (the planner's quasi-static model does
    not use it; its dynamic look-ahead keeps the rig config's servo). null keeps the rig config's gain."""

    kP_Nm_per_rad: float | None = 3.0
    kD_Nms_per_rad: float | None = 0.12

    def __post_init__(self) -> None:
        for key in ("kP_Nm_per_rad", "kD_Nms_per_rad"):
            v = getattr(self, key)
            check(v is None or v >= 0, key, f"feedback gain must be >= 0 or null, got {v}")


@dataclass(frozen=True)
class MismatchConfig:
    """The rig the trials run on versus the planner's model. Scales are actual / nominal; offsets are added.

    Per-finger values are [left, right]. ``marker_offset_m`` moves each of the three markers on the object's face
    (object frame, m) while the pose estimator keeps the nominal layout: a calibration error of the marker placement.
    """

    object_mass_scale: float = 1.0
    #: added to the object's centre of mass (object frame, m); the inertia follows by the parallel-axis rule
    object_com_offset_m: list[Any] = field(default_factory=lambda: [0.0, 0.0])
    tilt_offset_deg: float = 0.0
    #: actual viscous / Coulomb joint friction ([left, right]); null keeps the rig config's values
    joint_viscous_Nms: list[Any] | None = None
    joint_coulomb_Nm: list[Any] | None = None
    torque_constant_scale: list[Any] = field(default_factory=lambda: [1.0, 1.0])
    marker_offset_m: list[Any] = field(default_factory=lambda: [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])

    def __post_init__(self) -> None:
        # lists are typed Any so that integers on the command line (`[1, 1]`) are accepted; checked numeric here
        for key in ("object_com_offset_m", "joint_viscous_Nms", "joint_coulomb_Nm", "torque_constant_scale"):
            v = getattr(self, key)
            check(v is None or all(_is_number(x) for x in v), key, f"needs numbers, got {v}")
        check(
            all(isinstance(row, list | tuple) and all(_is_number(x) for x in row) for row in self.marker_offset_m),
            "marker_offset_m",
            f"needs three [dx, dy] rows of numbers, got {self.marker_offset_m}",
        )
        check(self.object_mass_scale > 0, "object_mass_scale", f"must be > 0, got {self.object_mass_scale}")
        check(len(self.object_com_offset_m) == 2, "object_com_offset_m", "needs [dx, dy] in metres")
        check(
            -30 < self.tilt_offset_deg < 30, "tilt_offset_deg", f"must be within +-30 deg, got {self.tilt_offset_deg}"
        )
        for key in ("joint_viscous_Nms", "joint_coulomb_Nm"):
            v = getattr(self, key)
            check(v is None or (len(v) == 2 and min(v) >= 0), key, f"needs [left, right] >= 0 or null, got {v}")
        check(
            len(self.torque_constant_scale) == 2 and min(self.torque_constant_scale) > 0,
            "torque_constant_scale",
            f"needs [left, right] > 0, got {list(self.torque_constant_scale)}",
        )
        check(
            len(self.marker_offset_m) == 3 and all(len(m) == 2 for m in self.marker_offset_m),
            "marker_offset_m",
            "needs three [dx, dy] rows (one per marker, object frame, m)",
        )


@dataclass(frozen=True)
class TrialConfig:
    """The trial loop around the rig and the camera."""

    #: encoder resolution of both joints; the velocity finger's error e_k is read from it
    encoder_counts_per_rev: int = 131072
    #: in-loop camera frame rate (Hz); overrides camera.frame_rate_hz (null keeps the camera config's rate)
    camera_rate_hz: float | None = 25.0
    #: camera frames kept in the trial log: every n-th frame (0: none); overrides camera.log.decimation
    frame_decimation: int = 5
    #: the object has reached the goal when its final true pose is within these of the plan's goal pose
    goal_tol_position_m: float = 0.005
    goal_tol_orientation_deg: float = 3.0

    def __post_init__(self) -> None:
        check(self.encoder_counts_per_rev >= 16, "encoder_counts_per_rev", "must be >= 16")
        check(self.camera_rate_hz is None or self.camera_rate_hz > 0, "camera_rate_hz", "must be > 0 or null")
        check(self.frame_decimation >= 0, "frame_decimation", "must be >= 0 (0 = no frames)")
        check(self.goal_tol_position_m > 0, "goal_tol_position_m", "must be > 0")
        check(self.goal_tol_orientation_deg > 0, "goal_tol_orientation_deg", "must be > 0")


@dataclass(frozen=True)
class InjectedFault:
    """An impulse on the object's centre of mass at ``t_s`` in the listed trials (to exercise fault handling)."""

    trials: list[int] = field(default_factory=list)
    t_s: float = 1.0
    impulse_Ns: list[float] = field(default_factory=lambda: [0.0, 1.5])

    def __post_init__(self) -> None:
        check(all(k >= 1 for k in self.trials), "inject.trials", f"trial numbers start at 1, got {list(self.trials)}")
        check(self.t_s >= 0, "inject.t_s", "must be >= 0")
        check(len(self.impulse_Ns) == 2, "inject.impulse_Ns", "needs [Jx, Jy] in N s (world frame)")


@dataclass(frozen=True)
class FaultConfig:
    """Dropped / ejected detection from the camera (the monitor never reads the simulator's state).

    The trial is failed and stopped when the measured object origin leaves the workspace box, strays more than
    ``max_deviation_m`` from the planned pose, or the markers stay lost for ``max_lost_s``.
    """

    workspace_x_m: list[float] = field(default_factory=lambda: [-0.16, 0.16])
    workspace_y_m: list[float] = field(default_factory=lambda: [-0.03, 0.25])
    max_deviation_m: float = 0.05
    max_lost_s: float = 0.3
    inject: InjectedFault = field(default_factory=InjectedFault)

    def __post_init__(self) -> None:
        for key in ("workspace_x_m", "workspace_y_m"):
            v = list(getattr(self, key))
            check(len(v) == 2 and v[0] < v[1], key, f"needs [min, max] with min < max, got {v}")
        check(self.max_deviation_m > 0, "max_deviation_m", "must be > 0")
        check(self.max_lost_s > 0, "max_lost_s", "must be > 0")
