"""One direct-drive finger of the whole-arm rig, simulated in Pymunk (the plant of the ``finger`` experiment).

A single rigid link of length L (SPEC §1: 0.15 m) turns about its base joint in the plane of a support plate tilted
``tilt_deg`` from vertical, so gravity acts in the plane with magnitude g cos(tilt) along -y. The joint is driven by a
motor with torque constant factor ``kt`` (commanded torque u -> applied kt * sat(u), saturated at tau_limit = 7 N·m)
and resisted by viscous and Coulomb friction. A payload (a point mass at the tip) can be attached that the controller
does not know. The simulated dynamics are those Pymunk integrates for

    J_O thetadd = kt sat(u) - b thetad - tau_c tanh(thetad / w_c) - m_tot g_t r_c cos(theta) + w

with J_O the link+rotor+payload inertia about the joint, r_c the distance of the centre of mass from the joint and
w a small random torque disturbance (motor ripple; from the trial's Generator). Pymunk integrates with its own
semi-implicit Euler at ``physics_dt``; friction is applied as an external torque re-evaluated every physics step.
The controller runs at ``control_dt`` (zero-order hold over ``control_dt / physics_dt`` physics steps) and reads an
encoder quantised to ``encoder_counts`` per revolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk

from ilcframe.experiment import check

G = 9.81


@dataclass(frozen=True)
class FingerRigConfig:
    link_length: float = 0.15  # m (SPEC §1)
    link_width: float = 0.020  # m (SPEC §1 default)
    link_mass: float = 0.08  # kg (aluminium bar)
    joint_inertia: float = 5e-3  # kg m^2, rotor + link about the joint (SPEC §1 default)
    payload_mass: float = 0.10  # kg at the tip, unknown to the controller
    tilt_deg: float = 15.0  # plate tilt from vertical
    viscous_friction: float = 0.05  # N m s / rad
    coulomb_friction: float = 0.02  # N m
    coulomb_width: float = 0.01  # rad/s, smoothing of the Coulomb term
    torque_constant_factor: float = 1.0  # applied / commanded torque
    tau_limit: float = 7.0  # N m (SPEC §1)
    torque_noise_std: float = 0.002  # N m, per control sample
    encoder_counts: int = 2**17  # counts per revolution
    physics_dt: float = 0.001  # s
    control_dt: float = 0.005  # s

    def __post_init__(self) -> None:
        for name in ("link_length", "link_width", "link_mass", "joint_inertia", "tau_limit", "physics_dt",
                     "control_dt", "torque_constant_factor"):
            check(getattr(self, name) > 0, name, f"must be > 0, got {getattr(self, name)}")
        for name in ("payload_mass", "viscous_friction", "coulomb_friction", "torque_noise_std"):
            check(getattr(self, name) >= 0, name, f"must be >= 0, got {getattr(self, name)}")
        check(self.coulomb_width > 0, "coulomb_width", "must be > 0")
        check(-90 < self.tilt_deg <= 90, "tilt_deg", f"must be in (-90, 90], got {self.tilt_deg}")
        check(self.encoder_counts >= 16, "encoder_counts", "must be >= 16")
        ratio = self.control_dt / self.physics_dt
        check(abs(ratio - round(ratio)) < 1e-9 and ratio >= 1, "control_dt",
              f"must be an integer multiple of physics_dt={self.physics_dt}, got {self.control_dt}")
        link_inertia = self.link_mass * self.link_length**2 / 3
        check(self.joint_inertia > link_inertia, "joint_inertia",
              f"must exceed the link's own inertia about the joint m L^2/3 = {link_inertia:.3g} kg m^2")

    @property
    def substeps(self) -> int:
        return round(self.control_dt / self.physics_dt)

    @property
    def g_plane(self) -> float:
        return G * math.cos(math.radians(self.tilt_deg))


class SingleFingerRig:
    """A freshly built Pymunk space per trial, so every trial starts from the same state bit for bit."""

    def __init__(self, cfg: FingerRigConfig, theta0: float):
        self.cfg = cfg
        c = cfg
        self.space = pymunk.Space()
        self.space.gravity = (0.0, -c.g_plane)
        m_tot = c.link_mass + c.payload_mass
        r_c = (c.link_mass * c.link_length / 2 + c.payload_mass * c.link_length) / m_tot
        j_joint = c.joint_inertia + c.payload_mass * c.link_length**2
        # Pymunk's moment is about the centre of gravity: parallel-axis shift from the joint.
        body = pymunk.Body(mass=m_tot, moment=j_joint - m_tot * r_c**2)
        body.center_of_gravity = (r_c, 0.0)
        # Angle before position: setting the angle turns the body about its centre of gravity, which would carry
        # the origin (the joint axis) off (0, 0) by 2 r_c sin(theta0 / 2).
        body.angle = theta0
        body.position = (0.0, 0.0)  # the body origin is the joint axis
        link = pymunk.Poly(body, [(0, -c.link_width / 2), (c.link_length, -c.link_width / 2),
                                  (c.link_length, c.link_width / 2), (0, c.link_width / 2)])
        link.sensor = True  # nothing to collide with; the link shape is kept for drawing
        pivot = pymunk.PivotJoint(self.space.static_body, body, (0.0, 0.0))
        self.space.add(body, link, pivot)
        self.body = body
        self._count = 2 * math.pi / c.encoder_counts

    def encoder(self) -> tuple[float, float]:
        """Quantised joint angle and the (unquantised) joint rate, rad and rad/s."""
        return round(self.body.angle / self._count) * self._count, self.body.angular_velocity

    def true_state(self) -> tuple[float, float]:
        return self.body.angle, self.body.angular_velocity

    def step(self, u: float, disturbance: float = 0.0) -> float:
        """Apply command u (N m) for one control period; returns the torque the motor actually produced."""
        c = self.cfg
        applied = c.torque_constant_factor * min(max(u, -c.tau_limit), c.tau_limit) + disturbance
        for _ in range(c.substeps):
            w = self.body.angular_velocity
            friction = c.viscous_friction * w + c.coulomb_friction * math.tanh(w / c.coulomb_width)
            self.body.torque = applied - friction
            self.space.step(c.physics_dt)
        return applied
