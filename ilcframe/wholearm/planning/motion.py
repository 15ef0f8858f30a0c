"""One planner motion: the velocity finger turns while a contact set is kept, until the contact state changes.

SPEC §1 "Planner" phase 1: from a subgoal q0, move the velocity-controlled finger V in direction ``sign`` (+1
CCW, -1 CW) while (i) the kept contacts S stay closed (eq. 1, by the Newton projection of
:meth:`~ilcframe.wholearm.planning.mechanics.Mechanics.project`), (ii) quasi-static equilibrium holds (a non-empty
torque range of the torque finger, eqs. 2-3) and (iii) nothing penetrates. The motion stops at the first
event, located by bisection on theta_V to ``event_tol_rad``:

==================  ================================================================  =================
event               meaning                                                           new subgoal?
==================  ================================================================  =================
contact_made        another vertex reaches an edge (object vs environment / a link)   yes
slide_off           a kept contact's vertex reaches the end of its edge               yes
equilibrium_lost    the torque range becomes empty (a contact force reaches its       yes
                    margin: the contact can break); with 3 contacts: a contact force
                    of the unique equilibrium reaches the margin
goal                the object pose is within the goal tolerance (stops at the        yes
                    closest point of the motion)
travel              the random travel was used up without an event                    yes
joint_limit         a joint stop                                                      if it moved
links_collide       the two finger links would overlap                                if it moved
singular            eq. 1 no longer determines the motion / Newton fails              if it moved
unstable            (3 contacts) the torque finger's equilibrium becomes unstable     if it moved
==================  ================================================================  =================

Two kinds of motion:

- *kinematic* (|S| >= 4): eq. 1 determines the object and torque-finger motion from theta_V; any torque inside
  the range holds the object (the paper's quasi-static manipulation);
- *torque-held* (|S| = 3, one or more contacts on each finger or the environment, the torque finger touching):
  the contacts leave one degree of freedom at fixed theta_V; eq. 2 then has a unique solution, so the torque
  finger's torque selects the configuration. The motion holds that torque constant (the paper holds the torque
  constant around dynamic parts) and follows the equilibrium: gaps_S = 0 and tau_T*(q) = tau. It is accepted
  only while that equilibrium is stable (:meth:`~ilcframe.wholearm.planning.mechanics.Mechanics.family_stiffness` > 0).

The path is stored densely (every ``step`` of theta_V) so phase 2 can re-project its references from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ilcframe.errors import SingularContactError
from ilcframe.wholearm.mechanics.layout import FINGERS
from ilcframe.wholearm.planning.mechanics import Features, Mechanics

BLOCKING_EVENTS = ("joint_limit", "links_collide", "singular", "unstable")


@dataclass(frozen=True)
class MotionSettings:
    """Numerical settings of a motion (from the planner config)."""

    step_rad: float = np.deg2rad(0.5)
    event_tol_rad: float = 1e-6
    penetration_tol_m: float = 1e-5
    #: the vertex of a kept contact may overhang its edge's ends by this much (m) before it slides off
    edge_margin_m: float = 0.0
    #: a released contact must open at least this fast (m/rad of theta_V) at the start
    release_rate_min: float = 1e-6
    #: a torque-held motion needs d tau_T* / d theta_T above this (N m/rad)
    min_stiffness: float = 1e-3


@dataclass(frozen=True)
class Kept:
    """What a motion keeps: contact features S (in :meth:`Geometry.ordered` order), velocity finger V, and for
    a torque-held motion (|S| = 3) the constant torque ``tau`` of the torque finger (None: kinematic)."""

    S: Features
    V: int
    tau: float | None = None

    @property
    def T(self) -> int:
        return 1 - self.V

    @property
    def kind(self) -> str:
        return "kinematic" if self.tau is None else "torque"


@dataclass
class Motion:
    """A motion from q0 keeping ``kept`` in direction ``sign``; the path and why it ended.

    path_theta (k,) theta_V samples (monotone), path_q (k, 5) configurations, ending in the event's
    configuration.
    """

    kept: Kept
    sign: int
    path_theta: np.ndarray
    path_q: np.ndarray
    event: str
    detail: str = ""

    @property
    def S(self) -> Features:
        return self.kept.S

    @property
    def V(self) -> int:
        return self.kept.V

    @property
    def q_end(self) -> np.ndarray:
        return self.path_q[-1]

    @property
    def travel(self) -> float:
        return float(abs(self.path_theta[-1] - self.path_theta[0]))


class Follower:
    """Runs motions on one :class:`Mechanics` model."""

    def __init__(self, mech: Mechanics, settings: MotionSettings):
        self.m = mech
        self.s = settings
        self.limits = [f.limits for f in mech.rig.fingers]
        self.margin = mech.rig.mechanics.force_margin_N
        self.tau_limit = mech.rig.tau_limit

    # ------------------------------------------------------------------------------------------ checks
    def check(self, k: Kept, q: np.ndarray) -> tuple[str, str]:
        """("", "") if q is a valid configuration of the motion, else (event, detail)."""
        for f in (0, 1):
            lim = self.limits[f]
            if lim is not None and not lim[0] <= q[f] <= lim[1]:
                return "joint_limit", f"finger {FINGERS[f]} at {np.rad2deg(q[f]):.1f} deg"
        m = self.s.edge_margin_m
        for feat in k.S:
            s = self.m.geo.edge_position(feat, q)
            length = self.m.geo.edge_length(feat)
            if s < -m / length or s > 1 + m / length:
                return "slide_off", feat.label()
        sep = self.m.geo.separations(q)
        if sep["links"] < 0:
            return "links_collide", f"links overlap by {-sep['links'] * 1e3:.2f} mm"
        for body, d in sep.items():
            if body != "links" and d < -self.s.penetration_tol_m:
                return "contact_made", body
        return self.check_equilibrium(k, q)

    def check_equilibrium(self, k: Kept, q: np.ndarray) -> tuple[str, str]:
        """Kinematic: eq. 1 determined and the torque range non-empty; torque-held: the unique equilibrium has
        compressive forces, a torque within the limit and is stable."""
        fname = FINGERS[k.T]
        if k.tau is None:
            try:
                sol = self.m.rates(k.S, q, k.V)
            except SingularContactError as e:
                return "singular", str(e).split(";")[0]
            if not sol.consistent:
                return "singular", "eq. 1 inconsistent for the kept contacts"
            tr = self.m.torque_range(k.S, q, k.T)
            if not tr.feasible:
                return "equilibrium_lost", f"torque range of finger {fname} empty ({tr.status})"
            return "", ""
        tau, f, cond = self.m.equilibrium_torque(k.S, q, k.T)
        if not np.isfinite(tau):
            return "singular", f"3-contact grasp matrix singular (condition {cond:.3g})"
        if np.min(f) < self.margin:
            return (
                "equilibrium_lost",
                f"a contact force of the 3-contact equilibrium fell to {np.min(f):.3g} N",
            )
        if abs(tau) > self.tau_limit:
            return "equilibrium_lost", f"finger {fname} would need {tau:.2f} N m"
        kst = self.m.family_stiffness(k.S, q, k.V)
        if not np.isfinite(kst) or kst < self.s.min_stiffness:
            return "unstable", f"finger {fname} equilibrium stiffness {kst:.3g} N m/rad"
        return "", ""

    def start_problem(self, k: Kept, q0: np.ndarray, sign: int, released: Features) -> str:
        """Why the motion cannot start ("" if it can): determined, equilibrium, released contacts open."""
        ev, _ = self.check_equilibrium(k, q0)
        if ev:
            return {"equilibrium_lost": "equilibrium"}.get(ev, ev)
        try:
            qd = self._qdot(k, q0, float(sign))
        except (SingularContactError, np.linalg.LinAlgError):
            return "singular"
        # a released contact strictly inside its edge must open; one at an edge's end may also leave the edge
        # sideways (the separating-axis test of the first step catches a real penetration)
        inner = tuple(f for f in released if 1e-6 < self.m.geo.edge_position(f, q0) < 1 - 1e-6)
        if inner:
            rate = self.m.geo.gap_jacobian(inner, q0) @ np.r_[qd[2:5], qd[:2]]
            if np.any(rate < self.s.release_rate_min):
                return "release_closes"
        return ""

    # ------------------------------------------------------------------------------------------ motion
    def _qdot(self, k: Kept, q: np.ndarray, thetadot_V: float) -> np.ndarray:
        if k.tau is None:
            return self.m.qdot(k.S, q, k.V, thetadot_V)
        return self.m.torque_qdot(k.S, q, k.V, thetadot_V)

    def _advance(self, k: Kept, q: np.ndarray, theta: float) -> np.ndarray | None:
        """Configuration at theta_V = theta from the nearby q: first-order predictor, Newton corrector."""
        guess = np.array(q, dtype=float)
        try:
            guess += self._qdot(k, q, 1.0) * (theta - q[k.V])
        except (SingularContactError, np.linalg.LinAlgError):
            pass
        guess[k.V] = theta
        if k.tau is None:
            p = self.m.project(k.S, guess, k.V)
        else:
            p = self.m.project_torque(k.S, guess, k.V, k.tau)
        return p.q if p.ok else None

    def _valid(self, k: Kept, q_from: np.ndarray, theta: float) -> tuple[np.ndarray | None, str, str]:
        q = self._advance(k, q_from, theta)
        if q is None:
            return None, "singular", "Newton projection failed"
        ev, det = self.check(k, q)
        return (q if not ev else None), ev, det

    def follow(
        self,
        k: Kept,
        q0: np.ndarray,
        sign: int,
        travel: float,
        goal_distance: Callable[[np.ndarray], float] | None = None,
    ) -> Motion:
        """Move theta_V from q0[V] by up to ``travel`` rad in direction ``sign`` keeping ``k``; see the module
        docstring for the events."""
        h = self.s.step_rad
        V = k.V
        thetas, qs = [float(q0[V])], [np.array(q0, dtype=float)]
        th0 = float(q0[V])
        best = goal_distance(q0) if goal_distance else np.inf
        while True:
            q = qs[-1]
            done = abs(thetas[-1] - th0)
            if done >= travel - 1e-12:
                return Motion(k, sign, np.array(thetas), np.array(qs), "travel")
            th = thetas[-1] + sign * min(h, travel - done)
            q_new, ev, det = self._valid(k, q, th)
            if q_new is None:
                q_end, th_end = self._bisect(k, q, thetas[-1], th)
                if th_end != thetas[-1]:
                    thetas.append(th_end)
                    qs.append(q_end)
                return Motion(k, sign, np.array(thetas), np.array(qs), ev, det)
            if goal_distance is not None:
                d = goal_distance(q_new)
                if best <= 1.0 and d > best:  # inside the tolerance and moving away: the previous was closest
                    return Motion(k, sign, np.array(thetas), np.array(qs), "goal", f"distance {best:.3f}")
                best = min(best, d)
            thetas.append(th)
            qs.append(q_new)

    def _bisect(self, k: Kept, q_good: np.ndarray, th_good: float, th_bad: float) -> tuple[np.ndarray, float]:
        while abs(th_bad - th_good) > self.s.event_tol_rad:
            mid = 0.5 * (th_good + th_bad)
            q_mid, _, _ = self._valid(k, q_good, mid)
            if q_mid is None:
                th_bad = mid
            else:
                th_good, q_good = mid, q_mid
        return q_good, th_good
