"""Motor and joint model of the whole-arm rig's fingers (SPEC §1 "Rig" and eq. 6).

Per physics step, for each finger, from the joint state (theta, thetadot) at the start of the step:

    velocity mode:  u = kP (theta_d(s) - theta) + kD (thetadot_d - thetadot) + tau_ff,
                    theta_d(s) = theta_d + thetadot_d * s      (s: time since the command was given)
    torque mode:    u = tau_ff
    motor torque:   tau_m = k_scale * clip(u, -tau_limit, tau_limit)
    joint friction: tau_f = -b thetadot - c * clip(thetadot / omega_eps, -1, 1)

and the finger body receives tau_m + tau_f. The torque limit is therefore exact (the clip is on the commanded
torque, as a driver's current limit); ``k_scale`` = actual / nominal torque constant models a motor that delivers
another torque than the controller believes. Coulomb friction is smoothed below ``omega_eps`` so the explicit step
does not chatter. Pure floats: this runs inside the physics loop.
"""

from __future__ import annotations

from dataclasses import dataclass

from ilcframe.wholearm.mechanics.modes import ControlMode


@dataclass(frozen=True)
class FingerCommand:
    """What one finger's driver is told. ``mode``: :attr:`ControlMode.VELOCITY` (PD + feedforward) or
    :attr:`ControlMode.TORQUE` (feedforward only), given as the member or its label ("velocity", "torque").

    theta_d (rad), thetadot_d (rad/s): the reference at the time the command is given; tau_ff (N m): feedforward.
    """

    mode: ControlMode = ControlMode.VELOCITY
    theta_d: float = 0.0
    thetadot_d: float = 0.0
    tau_ff: float = 0.0

    def __post_init__(self) -> None:
        try:
            mode = ControlMode.parse(self.mode)
        except ValueError as e:
            raise ValueError(f"finger command mode: {e}") from None
        object.__setattr__(self, "mode", mode)


def commanded_torque(cmd: FingerCommand, theta: float, thetadot: float, s: float, kP: float, kD: float) -> float:
    """u before saturation: eq. 6's PD plus feedforward in velocity mode, the feedforward in torque mode."""
    if cmd.mode is ControlMode.TORQUE:
        return cmd.tau_ff
    return kP * (cmd.theta_d + cmd.thetadot_d * s - theta) + kD * (cmd.thetadot_d - thetadot) + cmd.tau_ff


def motor_torque(u: float, tau_limit: float, k_scale: float) -> float:
    """Delivered motor torque: the command clipped at +-tau_limit, times the torque-constant ratio."""
    return k_scale * min(max(u, -tau_limit), tau_limit)


def friction_torque(thetadot: float, viscous: float, coulomb: float, omega_eps: float) -> float:
    """Joint friction torque (N m), opposing the motion."""
    return -viscous * thetadot - coulomb * min(max(thetadot / omega_eps, -1.0), 1.0)
