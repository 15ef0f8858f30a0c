"""Running the hand (SPEC §2): controllers built from config, one 20 s run per finger, and the error E.

A run of finger j starts from q = 0, qd = 0 (SPEC: all initial actual angles are zero) and tracks the cubic
fingertip reference (:mod:`ilcframe.hand.reference`) with the configured controller. The plant is the
finger's chain scaled by ``hand.plant`` (masses, lengths) plus unmodelled viscous joint friction; the controller
uses the nominal model. E_j = sum_i int_t0^tf (q_d,i - q_i)^2 dt (SPEC eq. 22), integrated as an ODE state.

Controllers are looked up by ``controller.name`` in :data:`CONTROLLERS`; each does its expensive set-up once
(the LQ Riccati solution) and then hands out torque laws with a given feedforward (for ILC).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ilcframe.errors import ConfigError
from ilcframe.hand.chain_sim import ChainPlant, TorqueLaw, simulate
from ilcframe.hand.config import ControllerConfig
from ilcframe.hand.lq import LQTrackingLaw, solve_tracking, spec_weights
from ilcframe.hand.model import Finger, Hand, plant_params
from ilcframe.hand.pid import ComputedTorquePID, PIDGains
from ilcframe.hand.planar_chain import PlanarChain
from ilcframe.hand.reference import JointReference
from ilcframe.hand.signal import UniformSignal


class LQController:
    """Feedback-linearised finite-time LQ tracking (SPEC eqs. 5–20); the DRE is solved at construction."""

    def __init__(self, cfg: ControllerConfig, finger: Finger, ref: JointReference):
        self.model = finger.chain()
        weights = spec_weights(finger.n, r_scale=cfg.r_scale, layout=cfg.q_layout)
        u_ref = ref.qdd if cfg.reference_input == "qdd" else None
        self.solution = solve_tracking(weights, cfg.alpha, ref.t, ref.z(), u_ref=u_ref)

    def law(self, feedforward: UniformSignal | None = None) -> TorqueLaw:
        return LQTrackingLaw(self.model, self.solution, feedforward)


class PIDController:
    """Computed-torque PID with the finger's gains from ``controller.gains.<finger>``."""

    def __init__(self, cfg: ControllerConfig, finger: Finger, ref: JointReference):
        if finger.name not in cfg.gains:
            raise ConfigError(f"controller.gains.{finger.name}", "no PID gains for this finger", ", ".join(cfg.gains))
        g = cfg.gains[finger.name]
        self.gains = PIDGains(np.asarray(g.kp, float), np.asarray(g.ki, float), np.asarray(g.kd, float))
        if self.gains.kp.size != finger.n:
            raise ConfigError(f"controller.gains.{finger.name}.kp", f"need {finger.n} gains, got {self.gains.kp.size}")
        self.model = finger.chain()
        self.reference = ref.signal()
        self.cfg = cfg

    def law(self, feedforward: UniformSignal | None = None) -> TorqueLaw:
        return ComputedTorquePID(
            self.model,
            self.gains,
            self.reference,
            feedforward,
            integral_limit=self.cfg.integral_limit,
            include_reference_acceleration=self.cfg.include_reference_acceleration,
        )


#: controller.name -> class(cfg, finger, reference) with .law(feedforward)
CONTROLLERS = {"lq": LQController, "pid": PIDController}


def make_controller(cfg: ControllerConfig, finger: Finger, ref: JointReference):
    return CONTROLLERS[cfg.name](cfg, finger, ref)


def make_plant(finger: Finger, plant_cfg) -> ChainPlant:
    """The simulated finger: ``hand.plant``'s scaled chain with its viscous friction."""
    params = plant_params(finger, plant_cfg)
    chain = finger.model if params == finger.params else PlanarChain(params)
    return ChainPlant.of(chain, plant_cfg.viscous_friction)


@dataclass
class FingerRun:
    """One finger's run on the output grid t (N,): desired and actual angles, errors, torques (N, n); E."""

    finger: str
    t: np.ndarray
    q_des: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    error: np.ndarray
    tau: np.ndarray | None
    E: float
    nfev: int
    wall_s: float


#: |q| of any joint beyond which a run is diverged (8 turns: no finger gets there under control). Stopping here,
#: not at the integrator's overflow, ends an unstable run in a fraction of a second instead of minutes of ever
#: smaller steps on exploding states.
DIVERGED_ANGLE_RAD = 50.0


def run_finger(
    finger: Finger,
    ref: JointReference,
    law: TorqueLaw,
    plant: ChainPlant,
    t_out: np.ndarray,
    sim_cfg,
    record_torque: bool = True,
) -> FingerRun:
    """Simulate ``finger`` under ``law`` from rest at q = 0 and sample at t_out (N,)."""
    n = finger.n
    q_ref = UniformSignal(ref.t[0], ref.dt, ref.q)

    def sq_error(t: float, q: np.ndarray, _qd: np.ndarray) -> float:
        e = q_ref(t) - q
        return float(e @ e)

    start = time.perf_counter()
    traj = simulate(
        plant,
        law,
        np.zeros(n),
        np.zeros(n),
        t_out,
        running_cost=sq_error,
        record_torque=record_torque,
        method=sim_cfg.method,
        rtol=sim_cfg.rtol,
        atol=sim_cfg.atol,
        max_angle=DIVERGED_ANGLE_RAD,
    )
    wall = time.perf_counter() - start
    q_des = q_ref.sample(t_out)
    return FingerRun(
        finger=finger.name,
        t=t_out,
        q_des=q_des,
        q=traj.q,
        qd=traj.qd,
        error=q_des - traj.q,
        tau=traj.tau,
        E=traj.total_cost,
        nfev=traj.nfev,
        wall_s=wall,
    )


def output_grid(hand: Hand) -> np.ndarray:
    """t0, t0 + dt, ..., tf: the grid of recorded signals and of the ILC feedforward, (N,)."""
    n = round((hand.tf - hand.t0) / hand.dt)
    return hand.t0 + hand.dt * np.arange(n + 1)
