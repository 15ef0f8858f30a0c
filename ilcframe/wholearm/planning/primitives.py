"""The motion primitives of the search: which motions can start at a subgoal, drawn at random or toward the goal
(SPEC §1 "Planner", eqs. 1-5).

At a subgoal the closed contacts give the candidate *kept sets* S (no two pairings of one touching point; |S| >= 4
for a kinematic motion, 3 with both fingers touching for a torque-held one). For a drawn S the velocity finger V is
the rank rule's of eqs. 4-5 (:meth:`Mechanics.assignment`; a tie keeps the finger that reached the subgoal, or is
drawn with ``tie_break: search``); a motion starts if eq. 1 determines it, the torque range of T = 1 - V is
non-empty and every released contact strictly inside its edge opens
(:meth:`~ilcframe.wholearm.planning.motion.Follower.start_problem`). A goal-directed draw takes, among every
startable (S, V, direction), one whose first step lowers the goal distance, in proportion to the decrease. A
simulated transition (:mod:`ilcframe.wholearm.planning.dynamic`) is a dynamic push beyond the torque range or a
caging release short of it, drawn where gravity's moment about a single environment vertex turns the object.
"""

from __future__ import annotations

import itertools
from collections import Counter

import numpy as np

from ilcframe.wholearm.mechanics.statics import finger_gravity_term
from ilcframe.wholearm.planning.config import SearchConfig
from ilcframe.wholearm.planning.dynamic import SimAction, TransitionSimulator
from ilcframe.wholearm.planning.goal import GoalTest
from ilcframe.wholearm.planning.mechanics import Features, Mechanics
from ilcframe.wholearm.planning.motion import Follower, Kept
from ilcframe.wholearm.planning.network import Subgoal

#: a feature counts as closed at a subgoal within this gap (m): Newton's tolerance with room for rounding
CLOSED_TOL_M = 1e-8


def _no_shared_points(S: Features, mech: Mechanics, q: np.ndarray, tol: float) -> bool:
    """A kept set must not hold two pairings of one touching point (a vertex-vertex touch is one contact)."""
    pts = [mech.geo.contact(f, q).point for f in S]
    return all(np.hypot(*(a - b)) > tol for a, b in itertools.combinations(pts, 2))


class MotionPrimitives:
    """Draws the motions that can start at a subgoal (module docstring) on one model and goal."""

    def __init__(
        self, mech: Mechanics, cfg: SearchConfig, goal: GoalTest, sim: TransitionSimulator, follower: Follower
    ):
        self.m = mech
        self.cfg = cfg
        self.goal = goal
        self.sim = sim
        self.follower = follower
        self.tol = mech.rig.mechanics.contact_tol_m

    def closed(self, node: Subgoal) -> Features:
        """The touching features that are exactly closed at the subgoal (|gap| <= ``CLOSED_TOL_M``): the only
        ones a motion may keep or must open; a feature merely near (a travel that stopped short of a contact)
        is left to the motion's penetration test, which turns it into a contact event."""
        return tuple(f for f in node.touching if abs(self.m.geo.gap(f, node.q)) <= CLOSED_TOL_M)

    def kept_sets(self, node: Subgoal) -> list[Features]:
        """Candidate kept sets at a subgoal: subsets of its touching features with no shared points, of size
        >= 4 (kinematic motions) or, with ``torque_held_motions``, 3 with both fingers touching."""
        C = self.closed(node)
        out = []
        for k in range(3 if self.cfg.torque_held_motions else 4, len(C) + 1):
            for S in itertools.combinations(C, k):
                if k == 3 and {f.finger for f in S} & {0, 1} != {0, 1}:
                    continue
                if _no_shared_points(S, self.m, node.q, self.tol):
                    out.append(tuple(S))
        return out

    # ------------------------------------------------------------------------------------------ one expansion
    def draw_motion(self, node: Subgoal, rng: np.random.Generator, failures: Counter) -> tuple[Kept, int, float] | None:
        """A startable (kept, sign, travel) at ``node``, or None after ``tries_per_expansion`` attempts."""
        sets = self.kept_sets(node)
        if not sets:
            failures["fewer_than_3_contacts"] += 1
            return None
        for _ in range(self.cfg.tries_per_expansion):
            S = sets[int(rng.integers(len(sets)))]
            asg = self.m.assignment(S, node.q, node.velocity_finger)
            V = asg.velocity_finger
            if asg.tie and self.cfg.tie_break == "search":
                V = int(rng.integers(2))
            sign = 1 if rng.random() < 0.5 else -1
            travel = np.deg2rad(rng.uniform(self.cfg.travel_min_deg, self.cfg.travel_max_deg))
            tau = None
            if len(S) == 3:
                if not any(f.finger == 1 - V for f in S):
                    failures["torque_finger_free"] += 1
                    continue
                tau = self.m.equilibrium_torque(S, node.q, 1 - V)[0]
                if not np.isfinite(tau):
                    failures["singular"] += 1
                    continue
            kept = Kept(S, V, tau)
            released = tuple(f for f in self.closed(node) if f not in S)
            why = self.follower.start_problem(kept, node.q, sign, released)
            if not why:
                return kept, sign, travel
            failures[why] += 1
        return None

    def draw_goal_motion(self, node: Subgoal, rng: np.random.Generator) -> tuple[Kept, int, float] | None:
        """A goal-directed draw: among every startable (kept set, direction) at ``node``, one whose
        first-order step lowers the goal distance, drawn with probability proportional to the decrease; with
        the full travel."""
        cands, gains = [], []
        d0 = node.goal_distance
        for S in self.kept_sets(node):
            asg = self.m.assignment(S, node.q, node.velocity_finger)
            fingers = (0, 1) if asg.tie and self.cfg.tie_break == "search" else (asg.velocity_finger,)
            for V in fingers:
                tau = None
                if len(S) == 3:
                    if not any(f.finger == 1 - V for f in S):
                        continue
                    tau = self.m.equilibrium_torque(S, node.q, 1 - V)[0]
                    if not np.isfinite(tau):
                        continue
                kept = Kept(S, V, tau)
                released = tuple(f for f in self.closed(node) if f not in S)
                for sign in (1, -1):
                    if self.follower.start_problem(kept, node.q, sign, released):
                        continue
                    step = self.follower._qdot(kept, node.q, float(sign)) * self.follower.s.step_rad
                    gain = d0 - self.goal(node.q + step)
                    if gain > 0:
                        cands.append((kept, sign))
                        gains.append(gain)
        if not cands:
            return None
        p = np.asarray(gains) / np.sum(gains)
        kept, sign = cands[int(rng.choice(len(cands), p=p))]
        return kept, sign, np.deg2rad(self.cfg.travel_max_deg)

    def gravity_turn(self, node: Subgoal) -> float:
        """Gravity's moment (N m, CCW > 0) on the object about its environment vertex if it touches the
        environment at one of its vertices only; 0 otherwise."""
        env = [f for f in node.touching if f.finger is None]
        if not env or any(f.owner != "object" for f in env) or len({f.vertex for f in env}) != 1:
            return 0.0
        pivot = self.m.geo.object_polygon(node.q)[env[0].vertex]
        arm = self.m.geo.world_com(node.q) - pivot
        return float((arm[0] * self.m.rig.gravity[1] - arm[1] * self.m.rig.gravity[0]) * self.m.obj.mass)

    def caging_possible(self, node: Subgoal) -> bool:
        """The object touches the environment at one of its vertices only, and gravity turns it about it."""
        return abs(self.gravity_turn(node)) > 1e-3

    def caging_toward_goal(self, node: Subgoal) -> bool:
        """Caging is possible at ``node`` and gravity turns the object toward the goal orientation."""
        want = self.goal.pose[2] - node.q[4]
        want = (want + np.pi) % (2 * np.pi) - np.pi
        return bool(self.gravity_turn(node) * want > 1e-3 * abs(want))

    def draw_sim(
        self, node: Subgoal, rng: np.random.Generator, failures: Counter, kind: str | None = None
    ) -> SimAction | None:
        """A dynamic push or a caging release from ``node`` (see :mod:`ilcframe.wholearm.planning.dynamic`);
        ``kind`` "push" / "release", or None: drawn."""
        cfg = self.cfg
        C = self.closed(node)
        if kind is None:
            p_release = cfg.caging_probability if self.caging_possible(node) else 0.5
            kind = "release" if rng.random() < p_release else "push"
        asg = self.m.assignment(C, node.q, node.velocity_finger)
        V = int(rng.integers(2)) if asg.tie and self.cfg.tie_break == "search" else asg.velocity_finger
        T = 1 - V
        if not any(f.finger == T for f in C):
            failures["sim_torque_finger_free"] += 1
            return None
        sgn = self.sim.push_sign(C, node.q, T)
        tr = self.m.torque_range(C, node.q, T)
        if tr.feasible:
            lo, hi = tr.tau_min, tr.tau_max
        else:  # no quasi-static range: start from the torque that only carries the finger's own weight
            lo = hi = float(finger_gravity_term(self.m.rig, T, float(node.q[T])))
        if kind == "push":
            tau = (hi if sgn > 0 else lo) + sgn * rng.uniform(cfg.push_min_Nm, cfg.push_max_Nm)
        else:
            tau = (lo if sgn > 0 else hi) - sgn * rng.uniform(cfg.push_min_Nm, cfg.release_max_Nm)
        lim = self.m.rig.tau_limit
        dtheta = 0.0 if rng.random() < 0.4 else np.deg2rad(rng.uniform(-1, 1) * cfg.sim_move_max_deg)
        return SimAction(
            V, float(np.clip(tau, -lim, lim)), kind, self.hold_s, float(dtheta), float(rng.uniform(0.3, 1.0))
        )
