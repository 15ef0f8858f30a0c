"""Simulated transitions of the planner: dynamic pushes and caging releases, looked ahead in the Pymunk rig.

SPEC §1 "Manipulation modes": where quasi-static manipulation cannot reach the next contact state (the torque
range closes or splits), the torque finger pushes *beyond* its range (dynamic manipulation); where gravity can
turn the object about its environment vertex, the torque finger applies a torque on its *releasing* side of
the range and only confines the object (caging). Neither is quasi-static, so their outcome is not given by
eqs. 1-3: the planner predicts it with the rig simulator itself
(:class:`~ilcframe.wholearm.sim.rig.WholeArmRig` built from the planner's own rig and object layouts, the
look-ahead the rig was made for).

A :class:`SimAction` from subgoal q0: the velocity finger V holds still for ``hold_s`` (a control-mode swap
settles), then follows a rest-to-rest quintic of ``dtheta`` over ``move_s`` and holds; the torque finger T applies the
constant torque ``tau`` throughout (the paper holds the torque constant in and shortly before dynamic parts).
The simulation runs on the plan's time grid until the object and the fingers are at rest (``settle_window_s``
below the speed limits) or ``max_settle_s`` after the motion; the recorded samples become the references of
that stretch. The settled configuration, with theta_V set to its commanded end angle and the other coordinates
projected onto the touching contacts (:meth:`~ilcframe.wholearm.planning.mechanics.Mechanics.project`), is the new
subgoal. ``kind`` "push" (beyond the range on the side that presses the torque finger's contacts harder)
labels the stretch *dynamic*, "release" (the other side) labels it *caging*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.errors import GeometryError, JointLimitError
from ilcframe.trajectories import concatenate, hold, quintic
from ilcframe.wholearm.mechanics.layout import FINGERS
from ilcframe.wholearm.mechanics.modes import ControlMode
from ilcframe.wholearm.planning.features import Feature, join, split
from ilcframe.wholearm.planning.mechanics import Features, Mechanics
from ilcframe.wholearm.sim.motor import FingerCommand
from ilcframe.wholearm.sim.rig import WholeArmRig

SIM_KINDS = {"push": "dynamic", "release": "caging"}


@dataclass(frozen=True)
class SimSettings:
    """Settings of the look-ahead simulation."""

    dt: float = 0.01
    max_settle_s: float = 1.5
    settle_window_s: float = 0.1
    settle_speed_mps: float = 2e-3
    settle_rate_radps: float = 0.03
    #: the object is lost when its origin leaves |x| <= this or falls below y = -this (m)
    workspace_m: float = 0.25
    penetration_tol_m: float = 1e-5


@dataclass(frozen=True)
class SimAction:
    """V holds ``hold_s``, moves by ``dtheta`` (rad) in ``move_s``, holds; T applies ``tau`` (N m)."""

    V: int
    tau: float
    kind: str
    hold_s: float
    dtheta: float
    move_s: float

    @property
    def T(self) -> int:
        return 1 - self.V


@dataclass
class SimMotion:
    """A simulated transition: ``t`` (k,) from 0 at the dt of the plan, ``path_q`` (k, 5) the simulated
    configurations, ``theta_v_cmd`` (k,) / ``thetadot_v_cmd`` (k,) the velocity finger's commanded reference,
    ``q_end`` (5,) the projected model configuration of the new subgoal; ``S`` the contacts touching at the
    start."""

    action: SimAction
    S: Features
    t: np.ndarray
    path_q: np.ndarray
    theta_v_cmd: np.ndarray
    thetadot_v_cmd: np.ndarray
    q_end: np.ndarray
    event: str
    detail: str = ""

    @property
    def V(self) -> int:
        return self.action.V

    @property
    def travel(self) -> float:
        """How far the object moved: max-norm of the pose change (m and rad mixed; "did anything happen")."""
        return float(np.max(np.abs(self.path_q[-1, 2:] - self.path_q[0, 2:])))

    @property
    def duration(self) -> float:
        return float(self.t[-1])


def v_reference(action: SimAction, theta0: float, n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(theta_V (n,), thetadot_V (n,)) of the action's hold + quintic + hold on the grid k dt, k < n."""
    t = np.arange(n) * dt
    segs = [hold(theta0, 0.0, action.hold_s)]
    if action.dtheta != 0.0:
        segs.append(quintic(theta0, theta0 + action.dtheta, action.hold_s, action.move_s))
    q, qd, _ = concatenate(segs).evaluate(t)
    return q[:, 0], qd[:, 0]


class TransitionSimulator:
    """Runs :class:`SimAction` look-aheads in a Pymunk rig built from the planner's layouts."""

    def __init__(self, mech: Mechanics, settings: SimSettings):
        self.m = mech
        self.s = settings
        self.rig = WholeArmRig(mech.rig, mech.obj)
        self.tol = mech.rig.mechanics.contact_tol_m
        self.limits = [f.limits for f in mech.rig.fingers]

    def push_sign(self, S: Features, q: np.ndarray, T: int) -> float:
        """+1 if a positive torque of finger T presses its contacts in S harder, -1 if a negative one does."""
        J = sum(-self.m.geo.gap_jacobian((f,), q)[0, 3 + T] for f in S if f.finger == T)
        return 1.0 if J >= 0 else -1.0

    def run(self, q0: np.ndarray, S: Features, action: SimAction) -> SimMotion:
        """Simulate ``action`` from the model configuration q0 (5,); the event says how it ended."""
        s = self.s
        V, T = action.V, action.T
        theta0, pose0 = split(q0)
        n_motion = round((action.hold_s + (action.move_s if action.dtheta else 0.0)) / s.dt)
        n_max = n_motion + round(s.max_settle_s / s.dt) + 1
        th_cmd, thd_cmd = v_reference(action, float(theta0[V]), n_max, s.dt)
        try:
            self.rig.reset(theta0, pose0)
        except (GeometryError, JointLimitError) as e:
            return self._failed(action, S, q0, "sim_start", str(e))
        qs = [np.array(q0, dtype=float)]
        still = 0
        window = max(1, round(s.settle_window_s / s.dt))
        for k in range(1, n_max):
            cmds = [FingerCommand(), FingerCommand()]
            cmds[V] = FingerCommand(ControlMode.VELOCITY, float(th_cmd[k - 1]), float(thd_cmd[k - 1]))
            cmds[T] = FingerCommand(ControlMode.TORQUE, tau_ff=float(action.tau))
            self.rig.step(s.dt, cmds)
            st = self.rig.state(with_contacts=False)
            q = join(st.theta, st.pose)
            qs.append(q)
            if not (abs(q[2]) <= s.workspace_m and q[3] >= -s.workspace_m) or not np.all(np.isfinite(q)):
                return self._failed(
                    action, S, q0, "object_lost", f"object at {np.round(q[2:4], 3).tolist()} m"
                )
            for f in (0, 1):
                lim = self.limits[f]
                if lim is not None and not lim[0] + 1e-3 < q[f] < lim[1] - 1e-3:
                    return self._failed(
                        action, S, q0, "joint_limit", f"finger {FINGERS[f]} at its stop"
                    )
            slow = bool(
                np.hypot(*st.twist[:2]) < s.settle_speed_mps
                and np.max(np.abs(np.r_[st.twist[2], st.thetadot])) < s.settle_rate_radps
            )
            still = still + 1 if (slow and k >= n_motion) else 0
            if still >= window:
                return self._finish(action, S, np.array(qs), th_cmd[: k + 1], thd_cmd[: k + 1])
        return self._failed(action, S, q0, "not_settled", f"still moving {s.max_settle_s} s after the motion")

    def _failed(self, action: SimAction, S: Features, q0: np.ndarray, event: str, detail: str) -> SimMotion:
        z = np.zeros(1)
        return SimMotion(action, S, z, q0[None, :].copy(), z, z, q0.copy(), event, detail)

    def _finish(
        self, action: SimAction, S: Features, qs: np.ndarray, th_cmd: np.ndarray, thd_cmd: np.ndarray
    ):
        t = np.arange(len(qs)) * self.s.dt
        q_sim = qs[-1].copy()
        q_sim[action.V] = th_cmd[-1]
        q_end = self.settle_projection(q_sim, action.V)
        if q_end is None:
            return SimMotion(
                action, S, t, qs, th_cmd, thd_cmd, qs[-1], "sim_unprojectable", "contacts inconsistent"
            )
        sep = self.m.geo.separations(q_end)
        if min(v for k, v in sep.items() if k != "links") < -self.s.penetration_tol_m or sep["links"] < 0:
            return SimMotion(
                action, S, t, qs, th_cmd, thd_cmd, q_end, "sim_unprojectable", "projection penetrates"
            )
        return SimMotion(action, S, t, qs, th_cmd, thd_cmd, q_end, SIM_KINDS[action.kind])

    def settle_projection(self, q: np.ndarray, V: int) -> np.ndarray | None:
        """The model configuration nearest the simulated one: theta_V fixed, the other coordinates moved so
        that the touching contacts close exactly (dropping the worst contact while they are inconsistent)."""
        feats: list[Feature] = list(self.m.geo.touching(q, 2 * self.tol))
        while feats:
            p = self.m.project(tuple(feats), q, V)
            d = p.q - q
            if p.ok and np.max(np.abs(d[2:4])) < 5 * self.tol and np.max(np.abs(d[[0, 1, 4]])) < 0.05:
                return p.q
            gaps = np.abs(self.m.geo.gaps(tuple(feats), q))
            feats.pop(int(np.argmax(gaps)))
        return None
