"""The Pymunk finger turns about its joint axis for any start angle: held by the PD loop alone, it settles where
the static balance kP (theta_d - theta) = tau_g cos(theta) puts it (tau_g = m g l_c, the weight's moment)."""

from __future__ import annotations

import math

import pytest
from scipy.optimize import brentq

from ilcframe.finger.rig import FingerRigConfig, SingleFingerRig


@pytest.mark.parametrize("theta_deg", [0.0, 20.0, 70.0])
def test_the_held_link_settles_at_the_static_balance_of_its_weight(theta_deg):
    cfg = FingerRigConfig(coulomb_friction=0.0, torque_noise_std=0.0, encoder_counts=2**30)
    kP, kD = 2.0, 0.1
    theta_d = math.radians(theta_deg)
    rig = SingleFingerRig(cfg, theta_d)
    for _ in range(round(4.0 / cfg.control_dt)):  # 4 s: the PD loop's transient has died out
        theta, omega = rig.encoder()
        rig.step(kP * (theta_d - theta) - kD * omega, 0.0)
    tau_g = (cfg.link_mass * cfg.link_length / 2 + cfg.payload_mass * cfg.link_length) * cfg.g_plane
    balance = brentq(lambda th: kP * (theta_d - th) - tau_g * math.cos(th), theta_d - 1.0, theta_d + 0.1)
    # 2e-4 rad: the semi-implicit Euler settles to the balance; a joint axis carried off the pivot by the start
    # angle (2 r_c sin(theta_0 / 2)) moved the settled angle by 2.6e-3 rad at 20 deg
    assert rig.true_state()[0] == pytest.approx(balance, abs=2e-4)
