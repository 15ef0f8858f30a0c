"""Parameters of the tendon-driven index finger (SPEC §3, ``data/index_finger.md``) as a config schema.

The defaults are the published values collected in ``data/index_finger.md`` (Theodorou, Todorov & Valero-Cuevas,
ACC 2011; Valero-Cuevas, Zajac & Burgar 1998). Values marked *assumed* there are marked so here; each one is a
config value (``conf/tendon_finger/default.yaml`` mirrors these defaults, and a test checks that the two agree).

Units: metres, kilograms, seconds, newtons; moment arms are given in millimetres as in the source tables
(``*_mm`` keys) and converted to metres by the model. Tendon order everywhere: FDP, FDS, EC, EI, RI, UI, LU.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ilcframe.config.sections import check

TENDONS = ("FDP", "FDS", "EC", "EI", "RI", "UI", "LU")
JOINTS = ("MCP", "PIP", "DIP")
#: data/index_finger.md's assumed joint damping, N·m·s/rad, and the default (0.3 x that; docs/tendon_finger.md)
DATA_NOTE_DAMPING_NMS_PER_RAD = (0.005, 0.003, 0.002)
DAMPING_NMS_PER_RAD = (0.0015, 0.0009, 0.0006)

# ACC 2011 moment arms at theta = 0, mm (rows MCP, PIP, DIP; columns in TENDONS order; + = flexion).
ACC2011_ARMS_MM = [
    [8.32, 9.56, -8.30, -8.82, 5.62, 18.76, 4.21],
    [5.76, 4.13, -2.52, -2.52, 0.00, -1.70, -8.30],
    [3.96, 0.00, -0.94, -0.94, 0.00, -1.88, -5.84],
]


@dataclass(frozen=True)
class PostureArmsMm:
    """ACC 2011 Table I coefficients of the posture-dependent moment arms, mm (``moment_arms: posture``).

    FDP_i = fdp_d[i] + fdp_y[i] g(theta_i), FDS likewise at MCP and PIP; the bands are b + h theta
    (see :mod:`ilcframe.tendon.moment_arms`). ``fdp_y[2]`` (2.97) is **assumed**: the source row is misprinted.
    """

    fdp_d: list[float] = field(default_factory=lambda: [8.32, 5.76, 3.96])
    fdp_y: list[float] = field(default_factory=lambda: [8.32, 7.5, 2.97])
    fds_d: list[float] = field(default_factory=lambda: [9.56, 4.13])
    fds_y: list[float] = field(default_factory=lambda: [8.14, 6.73])
    ec_r: float = 8.30
    ei_r: float = 8.82
    es_r: float = 2.92
    te_r: float = 1.88
    rb_b: float = 2.54
    rb_h: float = -0.47
    ub_b: float = 1.70
    ub_h: float = 0.57
    ri_b: float = 5.62
    ri_h: float = -1.29
    ui_b: float = 18.76
    ui_h: float = -8.16
    lu_b: float = 12.53
    lu_h: float = -2.17

    def __post_init__(self) -> None:
        for name, n in (("fdp_d", 3), ("fdp_y", 3), ("fds_d", 2), ("fds_y", 2)):
            check(len(getattr(self, name)) == n, name, f"needs {n} values (one per joint)")


@dataclass(frozen=True)
class FingerParams:
    """The 13-state finger: point-mass chain, joint damping, moment arms, tendon activation and noise."""

    link_lengths_m: list[float] = field(default_factory=lambda: [0.0508, 0.0254, 0.01905])
    masses_kg: list[float] = field(default_factory=lambda: [0.05, 0.04, 0.03])
    #: **assumed** viscous joint damping b (diagonal), N·m·s/rad; thetaddot = I^-1 (T - h - b thetadot).
    #: 0.3 x the data note's first guess (0.005, 0.003, 0.002), the largest scale at which the paper's hand-tuned
    #: MPPI weights can reach the tap's target at all (docs/tendon_finger.md, "Joint damping")
    damping_nms_per_rad: list[float] = field(default_factory=lambda: list(DAMPING_NMS_PER_RAD))
    #: tendon-tension activation time constant tau, s
    tau_s: float = 0.04
    #: Brownian noise intensity on the tendon tensions, N/sqrt(s) (dF = ... dt + sigma dw)
    sigma: float = 0.1
    #: lower bounds on the tendon commands u, N (tendons only pull)
    u_min_n: list[float] = field(default_factory=lambda: [0.0] * 7)
    #: **assumed** upper bounds on u: maximal forces f0 of Valero-Cuevas 1998 (PCSA x 35 N/cm^2), N
    u_max_n: list[float] = field(default_factory=lambda: [143.5, 127.8, 48.7, 39.2, 145.6, 56.0, 12.6])
    #: "constant" (the table ``moment_arms_mm``) or "posture" (ACC 2011 Table I formulas, ``posture``)
    moment_arms: str = "constant"
    moment_arms_mm: list[list[float]] = field(default_factory=lambda: [list(r) for r in ACC2011_ARMS_MM])
    posture: PostureArmsMm = field(default_factory=PostureArmsMm)
    #: **assumed** extensor-mechanism weights (w1, w2, w3) for EC/EI at PIP and DIP (posture-dependent arms)
    extensor_weights: list[float] = field(default_factory=lambda: [0.5, 0.25, 0.25])
    #: **assumed** the posture-dependent arms evaluate the MCP formulas at theta1 - mcp_offset
    mcp_offset_deg: float = 180.0
    #: multiplies every moment arm (1.0 = nominal; the ILC experiment's plant uses e.g. 1.2 as a model mismatch)
    moment_arm_scale: float = 1.0

    def __post_init__(self) -> None:
        for name, n in (("link_lengths_m", 3), ("masses_kg", 3), ("damping_nms_per_rad", 3)):
            vals = getattr(self, name)
            check(len(vals) == 3, name, f"needs {n} values, one per joint (MCP, PIP, DIP), got {len(vals)}")
        check(all(0 < v <= 1 for v in self.link_lengths_m), "link_lengths_m",
              f"every link length must be in (0, 1] m (a finger), got {self.link_lengths_m}")
        check(all(0 < v <= 10 for v in self.masses_kg), "masses_kg",
              f"every mass must be in (0, 10] kg (a finger), got {self.masses_kg}")
        check(all(v >= 0 for v in self.damping_nms_per_rad), "damping_nms_per_rad", "damping must be >= 0")
        check(self.tau_s > 0, "tau_s", f"must be > 0, got {self.tau_s}")
        check(self.sigma >= 0, "sigma", f"must be >= 0, got {self.sigma}")
        for name in ("u_min_n", "u_max_n"):
            check(len(getattr(self, name)) == 7, name, f"needs 7 values, one per tendon {TENDONS}")
        check(
            all(lo < hi for lo, hi in zip(self.u_min_n, self.u_max_n)),
            "u_max_n",
            "every upper bound must exceed its lower bound u_min_n",
        )
        check(min(self.u_min_n) >= 0, "u_min_n", "tendons only pull: lower bounds must be >= 0")
        check(self.moment_arms in ("constant", "posture"), "moment_arms", repr(self.moment_arms), "constant, posture")
        rows = self.moment_arms_mm
        check(
            len(rows) == 3 and all(len(r) == 7 for r in rows),
            "moment_arms_mm",
            "must be a 3 x 7 table (rows MCP, PIP, DIP; columns FDP, FDS, EC, EI, RI, UI, LU)",
        )
        check(len(self.extensor_weights) == 3, "extensor_weights", "needs 3 weights (w1, w2, w3)")
        check(self.moment_arm_scale > 0, "moment_arm_scale", "must be > 0")
