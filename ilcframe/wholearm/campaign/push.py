"""A whole-arm reference built without the planner: the velocity finger slides the object along the palm, and
optionally the other finger pushes it back with the roles swapped.

For short campaigns, tests and benchmarks that should not depend on a contact-state plan. Start: the object resting
on its ``rest_edge`` on the floor, both fingers rotated in until they touch it
(:func:`~ilcframe.wholearm.mechanics.grasp.held_configuration`). The velocity finger V turns by ``travel_deg`` along a
rest-to-rest quintic (after ``hold_s``, over ``move_s``). With ``return_travel_deg`` set, the control modes then
swap (the other finger becomes V, holds still for ``switch_hold_s``, then turns by ``return_travel_deg`` over
``return_move_s``). The plan holds to ``duration_s``. The object keeps its floor contacts (y and orientation fixed)
and slides; the torque finger T follows it. Per sample (SPEC eqs. 1-3):

    x(t):        separation(link V at theta_V(t), object at (x, y0, phi0)) = gap     (V's link touches the object)
    theta_T(t):  separation(link T at theta_T, object) = gap                        (T follows, keeping its contact)
    [tau_lo, tau_hi](t): eqs. 2-3 for T on the contacts found at that configuration
    tau_T,j = a + s f_j min(width, cap),  j = 1, 2                                    (two different trial torques)

where a is the end of the range with the smaller magnitude (the gentlest holding torque; the other end is often the
motor limit, where the velocity finger balances any push) and s = +1 (a = tau_lo) or -1 (a = tau_hi) points into
the range.

Every sample is quasi-static; there are no constant-torque windows. A sample whose torque range is empty is refused
(the push would drop the object there): change the travel or the start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ilcframe.config.sections import ranged
from ilcframe.errors import InfeasiblePlanError
from ilcframe.experiment import check
from ilcframe.signals import time_grid
from ilcframe.trajectories import concatenate, hold, quintic
from ilcframe.wholearm.campaign.reference import Reference
from ilcframe.wholearm.mechanics.contacts import detect_contacts
from ilcframe.wholearm.mechanics.geometry import separation, transform
from ilcframe.wholearm.mechanics.grasp import held_configuration
from ilcframe.wholearm.mechanics.layout import FINGERS, ObjectLayout, RigLayout
from ilcframe.wholearm.mechanics.modes import ManipulationMode
from ilcframe.wholearm.mechanics.scene import finger_polygon, scene_of
from ilcframe.wholearm.mechanics.statics import statics_problem
from ilcframe.wholearm.mechanics.statics_lp import torque_range_solver


@dataclass(frozen=True)
class PushConfig:
    """The push task (module docstring)."""

    velocity_finger: str = "left"
    #: V's joint travel (deg; the left finger pushes to the right by turning clockwise: negative)
    travel_deg: float = -6.0
    hold_s: float = 0.2
    move_s: float = 1.0
    duration_s: float = 1.6
    dt_s: float = 0.01
    trial1_fraction: float = 0.5
    trial2_fraction: float = 0.3
    width_cap_Nm: float = 0.6
    gap_m: float = ranged(1e-5, ge=0)
    #: null: one push; else the other finger then pushes back by this much (deg; the right finger: positive)
    return_travel_deg: float | None = None
    return_move_s: float = 0.8
    switch_hold_s: float = 0.25

    def __post_init__(self) -> None:
        check(self.velocity_finger in FINGERS, "velocity_finger", repr(self.velocity_finger), ", ".join(FINGERS))
        check(self.hold_s > 0 and self.move_s > 0, "move_s", "hold_s and move_s must be > 0")
        check(self.duration_s > self.end_s, "duration_s", f"must exceed the motions' end, {self.end_s:g} s")
        check(self.return_move_s > 0 and self.switch_hold_s > 0, "return_move_s", "return_move_s, switch_hold_s > 0")
        check(0 < self.dt_s < self.duration_s, "dt_s", "must be in (0, duration_s)")
        check(0 < self.trial1_fraction < 1 and 0 < self.trial2_fraction < 1, "trial1_fraction", "must be in (0, 1)")
        check(self.trial1_fraction != self.trial2_fraction, "trial2_fraction", "must differ from trial1_fraction")
        check(self.width_cap_Nm > 0, "width_cap_Nm", "must be > 0")

    @property
    def swap_s(self) -> float | None:
        """Time of the control-mode swap (None for a single push)."""
        return None if self.return_travel_deg is None else self.hold_s + self.move_s

    @property
    def end_s(self) -> float:
        """When the last motion ends."""
        if self.return_travel_deg is None:
            return self.hold_s + self.move_s
        return self.hold_s + self.move_s + self.switch_hold_s + self.return_move_s


def _touch(f, lo: float, hi: float, what: str) -> float:
    if f(lo) * f(hi) > 0:
        raise InfeasiblePlanError(f"push reference: {what} has no touching solution in [{lo:.4f}, {hi:.4f}]")
    return float(brentq(f, lo, hi, xtol=1e-13))


def _rest_to_rest(a: float, b: float, t0: float, move: float, t_end: float, t: np.ndarray):
    traj = concatenate([hold(a, 0.0, t0), quintic(a, b, t0, move), hold(b, t0 + move, max(t_end - t0 - move, 1e-9))])
    q, qd, _ = traj.evaluate(t)
    return q[:, 0], qd[:, 0]


class _Follower:
    """Solves the sliding configuration sample by sample (module docstring), warm-started from the last one."""

    def __init__(self, rig: RigLayout, obj: ObjectLayout, pose0: np.ndarray, theta0: np.ndarray, gap: float):
        self.rig, self.obj, self.y, self.phi, self.gap = rig, obj, float(pose0[1]), float(pose0[2]), gap
        self.x, self.theta = float(pose0[0]), np.array(theta0, dtype=float)

    def solve(self, V: int, theta_V: float, t: float) -> tuple[np.ndarray, np.ndarray]:
        rig, obj, T = self.rig, self.obj, 1 - V
        link_V = finger_polygon(rig, V, theta_V)

        def gap_V(xx: float) -> float:
            return separation(link_V, transform(obj.vertices, np.array([xx, self.y, self.phi]))) - self.gap

        self.x = _touch(gap_V, self.x - 0.02, self.x + 0.02, f"the object at t = {t:.2f} s")
        pose = np.array([self.x, self.y, self.phi])
        world = transform(obj.vertices, pose)

        def gap_T(th: float) -> float:
            return separation(finger_polygon(rig, T, th), world) - self.gap

        th_T = _touch(gap_T, self.theta[T] - 0.2, self.theta[T] + 0.2, f"finger {T} at t = {t:.2f} s")
        self.theta[V], self.theta[T] = theta_V, th_T
        return pose, self.theta.copy()


def push_reference(rig: RigLayout, obj: ObjectLayout, cfg: PushConfig) -> Reference:
    """The push reference of the module docstring on the nominal rig and object."""
    V1 = FINGERS.index(cfg.velocity_finger)
    theta0, pose0 = held_configuration(rig, obj, gap=cfg.gap_m)
    t = time_grid(cfg.duration_s, cfg.dt_s)
    n = t.size
    V = np.full(n, V1)
    theta_V, thetadot_V = _rest_to_rest(
        float(theta0[V1]), float(theta0[V1]) + np.deg2rad(cfg.travel_deg), cfg.hold_s, cfg.move_s, cfg.duration_s, t
    )
    follower = _Follower(rig, obj, pose0, theta0, cfg.gap_m)
    solver = torque_range_solver(rig)
    pose_d, theta_plan, lo, hi = np.zeros((n, 3)), np.zeros((n, 2)), np.zeros(n), np.zeros(n)
    swapped = False
    for i in range(n):
        if cfg.swap_s is not None and not swapped and t[i] >= cfg.swap_s - 1e-9:
            # the other finger takes over at its planned angle: hold, then push back
            swapped = True
            V[i:] = 1 - V1
            a = float(theta_plan[i - 1, 1 - V1])
            q, qd = _rest_to_rest(
                a,
                a + np.deg2rad(cfg.return_travel_deg),
                cfg.swap_s + cfg.switch_hold_s,
                cfg.return_move_s,
                cfg.duration_s,
                t,
            )
            theta_V[i:], thetadot_V[i:] = q[i:], qd[i:]
        pose, theta = follower.solve(int(V[i]), float(theta_V[i]), float(t[i]))
        T = 1 - int(V[i])
        contacts = detect_contacts(scene_of(rig, obj, theta, pose), rig.mechanics.contact_tol_m)
        tr = solver.solve(statics_problem(rig, obj, contacts, theta, pose, T))
        if not tr.feasible:
            raise InfeasiblePlanError(
                f"push reference: the torque range of finger {T} is empty at t = {t[i]:.2f} s "
                f"({len(contacts)} contacts, {tr.status}); reduce the travel"
            )
        pose_d[i], theta_plan[i], lo[i], hi[i] = pose, theta, tr.tau_min, tr.tau_max
    width = np.minimum(hi - lo, cfg.width_cap_Nm)
    from_lo = np.abs(lo) <= np.abs(hi)
    anchor, inward = np.where(from_lo, lo, hi), np.where(from_lo, 1.0, -1.0)
    back = "" if cfg.return_travel_deg is None else f", then back {cfg.return_travel_deg} deg"
    return Reference(
        t=t,
        velocity_finger=V,
        theta_V=theta_V,
        thetadot_V=thetadot_V,
        tau_T_first=anchor + inward * cfg.trial1_fraction * width,
        tau_T_second=anchor + inward * cfg.trial2_fraction * width,
        tau_lo=lo,
        tau_hi=hi,
        mode=np.full(n, ManipulationMode.QUASI_STATIC),
        constant_torque=np.zeros(n, dtype=bool),
        pose_d=pose_d,
        theta_plan=theta_plan,
        theta0=theta_plan[0].copy(),
        pose0=pose_d[0].copy(),
        goal_pose=pose_d[-1].copy(),
        source=f"push: finger {cfg.velocity_finger} turns {cfg.travel_deg} deg{back} ({obj.name})",
    )
