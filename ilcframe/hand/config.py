"""The ``hand:`` config section of the hand experiments (SPEC §2 Table 1), as validated dataclasses.

``load_hand(section)`` validates a section (DictConfig or mapping) and builds the :class:`~ilcframe.hand.model.Hand`;
errors name ``hand.<key>``. Units: m, kg, s; angles in config are degrees and say so in their key names.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from omegaconf import MISSING

from ilcframe.experiment import check, typed_section
from ilcframe.hand.model import Hand, build_hand


@dataclass
class HandFingerConfig:
    """One finger in config (SPEC §2 Table 1). Lengths m, masses kg, positions m in the local frame."""

    lengths: list[float] = MISSING
    masses: list[float] = MISSING
    tip_start: list[float] = MISSING
    tip_end: list[float] = MISSING
    q_min_deg: list[float] = MISSING
    q_max_deg: list[float] = MISSING
    translate: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rotate_x_deg: float = 0.0
    rotate_y_deg: float = 0.0
    elbow: int = 0  # 2-joint fingers: sign of q2, or 0 to choose the branch inside the joint limits

    def validate(self, name: str) -> None:
        """Checks naming ``fingers.<name>.<key>`` (called by HandConfig, which knows the finger's name)."""
        k = f"fingers.{name}"
        n = len(self.lengths)
        check(len(self.masses) == n, f"{k}.masses", f"need {n} values (one per link), got {len(self.masses)}")
        for key in ("q_min_deg", "q_max_deg"):
            got = len(getattr(self, key))
            check(got == n, f"{k}.{key}", f"need {n} values (one per joint), got {got}")
        check(
            all(lo < hi for lo, hi in zip(self.q_min_deg, self.q_max_deg)),
            f"{k}.q_max_deg",
            f"each upper limit must exceed its lower limit ({self.q_min_deg} .. {self.q_max_deg})",
        )
        check(len(self.tip_start) == 2, f"{k}.tip_start", "must be (x, y) in m")
        check(len(self.tip_end) == 2, f"{k}.tip_end", "must be (x, y) in m")
        check(len(self.translate) == 3, f"{k}.translate", "must be (x, y, z) in m")
        check(self.elbow in (-1, 0, 1), f"{k}.elbow", f"got {self.elbow}", "-1, 0, 1")


@dataclass
class PlantConfig:
    """How the simulated plant differs from the controller's model (1.0 / 0.0: identical)."""

    mass_scale: float = 1.0
    length_scale: float = 1.0
    viscous_friction: float = 0.0  # N·m·s/rad at every joint, unmodelled by the controllers

    def __post_init__(self) -> None:
        check(self.mass_scale > 0, "mass_scale", f"must be > 0, got {self.mass_scale}")
        check(self.length_scale > 0, "length_scale", f"must be > 0, got {self.length_scale}")
        check(self.viscous_friction >= 0, "viscous_friction", f"must be >= 0, got {self.viscous_friction}")


@dataclass
class SimConfig:
    """ODE solver of the plant (:mod:`ilcframe.hand.chain_sim`): a scipy ``solve_ivp`` method and tolerances."""

    method: str = "BDF"
    rtol: float = 1e-5
    atol: float = 1e-7

    def __post_init__(self) -> None:
        allowed = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
        check(self.method in allowed, "method", f"unknown {self.method!r}", ", ".join(allowed))
        check(0 < self.rtol < 1e-2, "rtol", f"must be in (0, 1e-2), got {self.rtol}")
        check(0 < self.atol < 1e-2, "atol", f"must be in (0, 1e-2), got {self.atol}")


@dataclass
class HandConfig:
    """The ``hand:`` config section (conf/hand/*.yaml)."""

    fingers: dict[str, HandFingerConfig] = MISSING
    radius: float = 0.010
    com_fraction: float = 0.5
    inertia_about: str = "joint"
    gravity: list[float] = field(default_factory=lambda: [0.0, -9.81])
    coupling_ratio: float = 2.0 / 3.0
    t0: float = 0.0
    tf: float = 20.0
    dt: float = 0.01  # sample interval of the recorded signals and of the ILC feedforward, s
    reference_dt: float = 0.005  # grid on which the IK reference and LQ gains are tabulated, s
    plant: PlantConfig = field(default_factory=PlantConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    active: list[str] | None = None  # the fingers that run (null: all of ``fingers``), e.g. [index] for a study

    def __post_init__(self) -> None:
        check(len(self.fingers) > 0, "fingers", "no fingers given")
        for name, finger in self.fingers.items():
            finger.validate(name)
        if self.active is not None:
            unknown = [n for n in self.active if n not in self.fingers]
            check(not unknown, "active", f"unknown finger(s) {unknown}", ", ".join(self.fingers))
            check(len(self.active) > 0 and len(set(self.active)) == len(self.active), "active",
                  f"must name each finger once, got {self.active}")
        check(self.tf > self.t0, "tf", f"must exceed t0 = {self.t0}, got {self.tf}")
        check(0 < self.reference_dt <= self.dt, "reference_dt", f"must be in (0, dt = {self.dt}]")
        check(self.dt < self.tf - self.t0, "dt", f"must be shorter than the horizon, got {self.dt}")
        check(len(self.gravity) == 2, "gravity", "must be a 2-vector in the finger frame, m/s^2")
        check(0 < self.coupling_ratio <= 2, "coupling_ratio", f"got {self.coupling_ratio}", "(0, 2]")
        check(self.inertia_about in ("joint", "com"), "inertia_about", f"got {self.inertia_about!r}", "joint, com")


@dataclass
class PIDGainsConfig:
    """Diagonal PID gains of one finger (one value per joint)."""

    kp: list[float] = MISSING
    ki: list[float] = MISSING
    kd: list[float] = MISSING


def _table3() -> dict[str, PIDGainsConfig]:
    # SPEC §2 Table 3 (GA-tuned in the paper): the thumb's own, and one set shared by the four 3-link fingers.
    thumb = PIDGainsConfig(kp=[976.0, 956.0], ki=[779.0, 279.0], kd=[170.0, 236.0])
    others = {"kp": [794.0, 398.0, 960.0], "ki": [960.0, 918.0, 914.0], "kd": [15.0, 59.0, 242.0]}
    return {"thumb": thumb, **{f: PIDGainsConfig(**others) for f in ("index", "middle", "ring", "little")}}


CONTROLLER_NAMES = ("lq", "pid")
REFERENCE_INPUTS = ("none", "qdd")


@dataclass
class ControllerConfig:
    """The ``controller:`` section: ``name`` picks LQ (eqs. 6–20) or computed-torque PID (Table 3)."""

    name: str = "lq"
    # LQ
    alpha: float = 10.0
    r_scale: float = 1.0 / 30.0  # R = r_scale I
    q_layout: str = "stacked"  # how SPEC's 2x2 Q blocks map onto the state (ilcframe.hand.lq.Q_LAYOUTS)
    reference_input: str = "qdd"  # u_r penalised in J: "none" (u_r = 0, SPEC eqs. literally) or "qdd" (qdd_d)
    # PID
    gains: dict[str, PIDGainsConfig] = field(default_factory=_table3)
    integral_limit: float | None = None  # anti-windup clamp on int e, rad s (None: none)
    include_reference_acceleration: bool = True

    def __post_init__(self) -> None:
        check(self.name in CONTROLLER_NAMES, "name", f"unknown {self.name!r}", ", ".join(CONTROLLER_NAMES))
        check(self.alpha >= 0, "alpha", f"must be >= 0, got {self.alpha}")
        check(self.r_scale > 0, "r_scale", f"must be > 0, got {self.r_scale}")
        check(self.q_layout in ("stacked", "per_joint"), "q_layout", repr(self.q_layout), "stacked, per_joint")
        check(
            self.reference_input in REFERENCE_INPUTS,
            "reference_input",
            repr(self.reference_input),
            ", ".join(REFERENCE_INPUTS),
        )
        check(
            self.integral_limit is None or self.integral_limit > 0,
            "integral_limit",
            "must be > 0 or null",
        )


def load_controller(section) -> ControllerConfig:
    return typed_section(section, ControllerConfig, "controller")


def load_hand(section) -> Hand:
    """Validate the ``hand:`` section and build the hand."""
    return build_hand(typed_section(section, HandConfig, "hand"))
