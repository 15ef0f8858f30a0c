"""Phase 1 of the planner: the randomized subgoal network (SPEC §1 "Planner", seed 001 §V.B).

    network = {G_init}
    repeat until a subgoal reaches G_goal or the budget (subgoals, expansions, seconds; all trees) is spent:
        if the network holds ``restart_subgoals`` subgoals: network = {G_init}, a fresh random stream
        if a new subgoal is owed an eager caging release (``eager_caging``: it touches the environment at one
            object vertex and gravity's moment about it turns the object toward the goal orientation): simulate
            that release from it, and go on with the next iteration
        pick a subgoal s: with probability ``goal_bias`` one of the 5 nearest the goal; otherwise uniformly
            (``selection: subgoal``) or a uniformly drawn cell of the object pose grid (x, y in ``cell_mm``,
            phi in ``cell_deg``), then a subgoal in it (``selection: cell``)
        with probability ``sim_probability`` (not on goal-biased draws): a simulated dynamic push or caging
            release from s (:mod:`ilcframe.wholearm.planning.dynamic`); otherwise:
        draw a kept contact set S among the contacts touching at s (|S| >= 4: eq. 1 determines the motion;
            with ``torque_held_motions`` also |S| = 3, both fingers touching: a torque-held motion)
        assign the velocity finger V for S by the rank rule of eqs. 4-5 (ties: ``tie_break``, relative to the
            velocity finger that reached s)
        draw a direction (+-1) and a travel (goal-biased: the startable motion whose first step approaches
            the goal, drawn in proportion to the approach, full travel); the motion must start: eq. 1
            determined, the released contacts open, the torque range of T = 1 - V non-empty
        follow it (:mod:`ilcframe.wholearm.planning.motion`) until the contact state changes, equilibrium is lost, the
            goal is reached or the travel is used up; its end (contacts closed exactly) is a new subgoal
        a new subgoal inside G_goal with ``goal.min_swaps`` control-mode swaps on its path is the goal unless
            ``accept`` refuses its path (the planner's: phase 2 cannot fit it into the task's duration)

A task asking for ``multi_swap.min_swaps`` or more control-mode swaps is searched with ``multi_swap``'s tie-break
and restarts (:meth:`SearchConfig.for_task`; docs/planner.md "Multi-swap tasks").

Why cells and eager caging (docs/planner.md "Search strategies"): uniform selection over subgoals spends the
budget where subgoals are dense, and a dynamic push that throws the object somewhere makes a dense cluster there
that then draws most expansions; drawing a cell first spreads them over the object poses reached. Caging is the
one transition gravity makes; under uniform selection the few subgoals where it leads on toward the goal are
rarely drawn for it. A motion followed from a subgoal before with the same kept contacts, direction and no
shorter travel is not followed again (the same steps reach the same event), which leaves the network unchanged.

Every subgoal keeps the motion that reached it, so the network is a tree rooted at G_init; the path to the
goal is unique and phase 2 re-traces it. The velocity finger of each motion is decided when the motion is
made, so "the control modes between consecutive subgoals" are the motions' V. All randomness comes from one
``np.random.default_rng(seed)``: the same seed and budget give the same network (unless ``max_time_s`` cuts
it). Without a plan the search raises :class:`~ilcframe.errors.InfeasiblePlanError` naming what it explored
(subgoals, contact states, how the motions ended, why motions could not start) and what blocked the subgoals
nearest the goal.
"""

from __future__ import annotations

import copy
import itertools
import logging
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ilcframe.errors import InfeasiblePlanError
from ilcframe.wholearm.mechanics.contacts import contact_state, detect_contacts
from ilcframe.wholearm.mechanics.scene import scene_of
from ilcframe.wholearm.mechanics.statics import finger_gravity_term
from ilcframe.wholearm.planning.config import SearchConfig
from ilcframe.wholearm.planning.dynamic import SIM_KINDS, SimAction, SimMotion, SimSettings, TransitionSimulator
from ilcframe.wholearm.planning.features import Feature, split
from ilcframe.wholearm.planning.mechanics import Features, Mechanics
from ilcframe.wholearm.planning.motion import BLOCKING_EVENTS, Follower, Kept, Motion, MotionSettings

log = logging.getLogger(__name__)
#: a goal-biased expansion starts from one of this many subgoals nearest the goal
GOAL_BIAS_POOL = 5
#: a feature counts as closed at a subgoal within this gap (m): Newton's tolerance with room for rounding
CLOSED_TOL_M = 1e-8


@dataclass
class Subgoal:
    """One node. q (5,) configuration; ``touching`` every feature in contact there; ``state`` the mechanics
    module's contact-state key; ``velocity_finger`` the V of the motion that reached it (the root: the task's
    initial one); ``motion`` that motion (None at the root); ``goal_distance`` normalised (<= 1 inside the
    goal); ``swaps`` the control-mode swaps on the path from the root; ``depth`` the motions on it."""

    index: int
    q: np.ndarray
    parent: int | None
    event: str
    velocity_finger: int
    touching: Features
    state: tuple
    motion: Motion | SimMotion | None
    goal_distance: float
    swaps: int = 0
    depth: int = 0


@dataclass
class Outcomes:
    """What the expansions of one subgoal did: start failures by reason, and per motion made (event, detail,
    turn of the object toward the goal orientation in rad, < 0 away from it)."""

    starts: Counter = field(default_factory=Counter)
    motions: list[tuple[str, str, float]] = field(default_factory=list)


#: start failures in words (the diagnosis of a failed search)
START_REASONS = {
    "equilibrium": "no torque of the torque finger holds the object there (eqs. 2-3: empty range)",
    "singular": "eq. 1 does not determine the motion with the kept contacts",
    "release_closes": "a contact to be released would close instead of opening",
    "fewer_than_3_contacts": "too few closed contacts to keep (eq. 1 needs 4)",
    "torque_finger_free": "the torque finger does not touch the object",
    "sim_torque_finger_free": "the torque finger does not touch the object (no push possible)",
    "joint_limit": "a joint is at its stop",
    "links_collide": "the links touch each other",
    "duplicate": "the motion only reached an existing subgoal",
    "sim_no_change": "a simulated push or release did not move the object",
    "sim_unprojectable": "a simulated push or release ended in no closable contact state",
    "sim_start": "the simulated rig cannot be set to the subgoal (bodies overlap or a joint is past its stop)",
    "not_settled": "a simulated push or release left the object moving",
}
#: motion events that end a motion without a constraint blocking it
FREE_EVENTS = ("travel", "goal", "contact_made", "dynamic", "caging")


@dataclass
class Network:
    """The grown network and what the search did."""

    subgoals: list[Subgoal]
    goal_index: int | None
    expansions: int
    elapsed_s: float
    events: Counter = field(default_factory=Counter)
    start_failures: Counter = field(default_factory=Counter)
    #: trees grown (``restart_subgoals``); ``subgoals`` holds the last one
    trees: int = 1

    def path(self) -> list[Subgoal]:
        """Subgoals from G_init to the goal (raises if there is none)."""
        if self.goal_index is None:
            raise InfeasiblePlanError("the network has no goal subgoal")
        return path_to(self.subgoals, self.goal_index)

    def n_states(self) -> int:
        return len({s.state for s in self.subgoals})


def path_to(subgoals: list[Subgoal], index: int) -> list[Subgoal]:
    """The tree's path from G_init to subgoal ``index``."""
    out: list[Subgoal] = []
    i: int | None = index
    while i is not None:
        out.append(subgoals[i])
        i = subgoals[i].parent
    return out[::-1]


def motion_settings(cfg: SearchConfig) -> MotionSettings:
    """The motion settings of a search config (radians inside)."""
    return MotionSettings(
        step_rad=np.deg2rad(cfg.step_deg),
        event_tol_rad=np.deg2rad(cfg.event_tol_deg),
        penetration_tol_m=cfg.penetration_tol_m,
    )


class GoalTest:
    """Normalised distance of a configuration's object pose from G_goal: max of |dx|, |dy| over the position
    tolerance and |dphi| (wrapped) over the orientation tolerance; <= 1 means inside G_goal."""

    def __init__(self, pose: np.ndarray, tol_position: float, tol_orientation: float):
        self.pose = np.asarray(pose, dtype=float)
        self.tol_p = tol_position
        self.tol_o = tol_orientation

    def __call__(self, q: np.ndarray) -> float:
        d = q[2:5] - self.pose
        dphi = (d[2] + np.pi) % (2 * np.pi) - np.pi
        return float(max(abs(d[0]) / self.tol_p, abs(d[1]) / self.tol_p, abs(dphi) / self.tol_o))

    def error(self, q: np.ndarray) -> tuple[float, float]:
        """(position error (m), orientation error (rad)) of q's object pose."""
        d = q[2:5] - self.pose
        return float(np.hypot(d[0], d[1])), float(abs((d[2] + np.pi) % (2 * np.pi) - np.pi))


def _no_shared_points(S: Features, mech: Mechanics, q: np.ndarray, tol: float) -> bool:
    """A kept set must not hold two pairings of one touching point (a vertex-vertex touch is one contact)."""
    pts = [mech.geo.contact(f, q).point for f in S]
    return all(np.hypot(*(a - b)) > tol for a, b in itertools.combinations(pts, 2))


class SubgoalSearch:
    """Grows the network for one model, start and goal."""

    def __init__(
        self,
        mech: Mechanics,
        cfg: SearchConfig,
        goal: GoalTest,
        min_swaps: int = 0,
        dt: float = 0.01,
        hold_s: float = 0.25,
        clock: Callable[[], float] = time.perf_counter,
        accept: Callable[[list[Subgoal]], str | None] | None = None,
    ):
        self.m = mech
        self.accept = accept
        self.cfg = cfg.for_task(min_swaps)
        self.goal = goal
        self.min_swaps = min_swaps
        self.clock = clock
        self.hold_s = hold_s
        self.tol = mech.rig.mechanics.contact_tol_m
        self.sim = TransitionSimulator(
            mech,
            SimSettings(dt=dt, max_settle_s=cfg.sim_max_settle_s, penetration_tol_m=cfg.penetration_tol_m),
        )
        self.follower = Follower(mech, motion_settings(cfg))

    # ------------------------------------------------------------------------------------------ nodes
    def make_subgoal(
        self, index: int, q: np.ndarray, parent: Subgoal | None, event: str, V: int, motion: Motion | None
    ) -> Subgoal:
        q = self.close(q)
        if isinstance(motion, Motion):  # the motion ends where its subgoal is
            motion.path_q[-1] = q
            motion.path_theta[-1] = q[V]
        theta, pose = split(q)
        contacts = detect_contacts(scene_of(self.m.rig, self.m.obj, theta, pose), self.tol)
        swaps = 0 if parent is None else parent.swaps + int(V != parent.velocity_finger)
        return Subgoal(
            index=index,
            q=np.array(q, dtype=float),
            parent=None if parent is None else parent.index,
            event=event,
            velocity_finger=V,
            touching=self.m.geo.touching(q, self.tol),
            state=contact_state(contacts),
            motion=motion,
            goal_distance=self.goal(q),
            swaps=swaps,
            depth=0 if parent is None else parent.depth + 1,
        )

    def close(self, q: np.ndarray) -> np.ndarray:
        """Close the contacts touching at q exactly: an event stops a motion up to ``penetration_tol_m`` into
        its new contact, one contact more than eq. 1 needs, so all coordinates move (by about that much).
        Unchanged if they cannot all be closed nearby."""
        theta, pose = split(q)
        contacts = detect_contacts(scene_of(self.m.rig, self.m.obj, theta, pose), self.tol)
        p = self.m.close_all(tuple(Feature.of(c) for c in contacts), q)
        if p.ok and np.max(np.abs(p.q - q)) < 1e-3:
            return p.q
        return np.array(q, dtype=float)

    def _duplicate(self, sub: Subgoal, nodes: list[Subgoal]) -> bool:
        return any(n.state == sub.state and np.max(np.abs(n.q - sub.q)) < self.cfg.duplicate_tol for n in nodes)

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

    def run(self, q0: np.ndarray, V0: int) -> Network:
        """Grow the network from G_init = q0 (5,) with velocity finger V0; InfeasiblePlanError on failure."""
        cfg = self.cfg
        rng = np.random.default_rng(cfg.seed)
        t0 = self.clock()
        root = self.make_subgoal(0, q0, None, "init", V0, None)
        nodes = [root]
        events: Counter = Counter()
        failures: Counter = Counter()
        expansions = 0
        self.outcomes: dict[int, Outcomes] = {}  # per expanded subgoal: how its motions ended or failed to start
        self._followed: dict[tuple, tuple[float, Motion]] = {}  # (subgoal, kept, sign) -> (travel, motion)
        goal_index = 0 if root.goal_distance <= 1 and self.min_swaps == 0 else None
        self.rejected: list[str] = []  # why goal subgoals were not accepted (``accept``)
        cage_queue: list[Subgoal] = []  # new subgoals owed an eager caging release
        cells: dict[tuple[int, int, int], list[Subgoal]] = {}  # selection "cell": object pose cell -> subgoals
        keys: list[tuple[int, int, int]] = []  # the cells in the order they were first reached
        self._file(root, cells, keys)
        spent, self.trees = 0, 1  # subgoals of the trees given up (``restart_subgoals``), trees grown
        while goal_index is None:
            if (
                spent + len(nodes) >= cfg.max_subgoals
                or expansions >= cfg.max_expansions
                or self.clock() - t0 > cfg.max_time_s
            ):
                break
            if cfg.restart_subgoals and len(nodes) >= cfg.restart_subgoals:  # a fresh tree, its own stream
                spent += len(nodes)
                rng = np.random.default_rng([cfg.seed, self.trees])
                self.trees += 1
                nodes, cage_queue, cells, keys = [root], [], {}, []
                self.outcomes, self._followed = {}, {}
                self._file(root, cells, keys)
            expansions += 1
            caging = bool(cage_queue)
            biased = not caging and rng.random() < cfg.goal_bias
            if caging:
                node = cage_queue.pop()
            elif biased:
                near = sorted(nodes, key=self.pool_rank)[:GOAL_BIAS_POOL]
                w = 1.0 / (1.0 + np.array([n.depth for n in near], dtype=float)) ** 2  # shallow first: short paths
                node = near[int(rng.choice(len(near), p=w / w.sum()))]
            elif cfg.selection == "cell":
                members = cells[keys[int(rng.integers(len(keys)))]]
                node = members[int(rng.integers(len(members)))]
            else:
                node = nodes[int(rng.integers(len(nodes)))]
            tally = self.outcomes.setdefault(node.index, Outcomes())
            before = Counter(failures)
            motion = (
                self._release(node, rng, failures, events)
                if caging
                else self._expand(node, biased, rng, failures, events)
            )
            tally.starts.update(failures - before)
            if motion is None:
                continue
            tally.motions.append(self._outcome(node, motion))
            sub = self.make_subgoal(len(nodes), motion.q_end, node, motion.event, motion.V, motion)
            if self._duplicate(sub, nodes):
                failures["duplicate"] += 1
                continue
            nodes.append(sub)
            self._file(sub, cells, keys)
            if cfg.eager_caging and self.caging_toward_goal(sub):
                cage_queue.append(sub)
            if sub.goal_distance <= 1.0 + 1e-9 and sub.swaps >= self.min_swaps:
                why = self.accept(path_to(nodes, sub.index)) if self.accept else None
                if why is None:
                    goal_index = sub.index
                else:
                    self.rejected.append(why)
        self.subgoals_made = spent + len(nodes)  # over all trees
        net = Network(nodes, goal_index, expansions, self.clock() - t0, events, failures, self.trees)
        if goal_index is None:
            raise InfeasiblePlanError(self.failure_message(net))
        log.info(
            "phase 1: goal reached after %d expansions, %d subgoals, %.2f s",
            expansions,
            len(nodes),
            net.elapsed_s,
        )
        return net

    def pool_rank(self, node: Subgoal) -> float:
        """The goal-biased pool's key: goal distance + ``swap_weight`` x the control-mode swaps still missing."""
        return node.goal_distance + self.cfg.swap_weight * max(0, self.min_swaps - node.swaps)

    def _file(self, sub: Subgoal, cells: dict, keys: list) -> None:
        """Put ``sub`` into its cell of the object pose grid (``cell_mm``, ``cell_deg``)."""
        c = self.cfg
        key = (
            int(np.floor(sub.q[2] * 1e3 / c.cell_mm)),
            int(np.floor(sub.q[3] * 1e3 / c.cell_mm)),
            int(np.floor(np.rad2deg(sub.q[4]) / c.cell_deg)),
        )
        if key not in cells:
            cells[key] = []
            keys.append(key)
        cells[key].append(sub)

    def _expand(
        self, node: Subgoal, biased: bool, rng: np.random.Generator, failures: Counter, events: Counter
    ) -> Motion | SimMotion | None:
        """One expansion of ``node``: a motion that makes a new subgoal, or None (why: in ``failures``)."""
        cfg = self.cfg
        if not biased and rng.random() < cfg.sim_probability:
            action = self.draw_sim(node, rng, failures)
            if action is None:
                return None
            return self._simulated(node, action, failures, events)
        drawn = (self.draw_goal_motion(node, rng) if biased else None) or self.draw_motion(node, rng, failures)
        if drawn is None:
            return None
        kept, sign, travel = drawn
        motion = self._follow(node, kept, sign, travel)
        events[motion.event] += 1
        if motion.travel < 10 * self.follower.s.event_tol_rad:
            failures[f"no_travel_{motion.event}"] += 1
            self.outcomes.setdefault(node.index, Outcomes()).motions.append(self._outcome(node, motion))
            return None
        return motion

    def _follow(self, node: Subgoal, kept: Kept, sign: int, travel: float) -> Motion:
        """``Follower.follow`` from ``node``; a motion followed from there before with the same kept contacts,
        direction and no shorter travel is handed back as a copy instead of followed again. That is exact:
        a motion is a function of its inputs, and one that ended at an event before its travel ran out (with a
        full step to spare) takes the same steps to the same event under any longer travel. In the regular roll's
        seed-4 search 132 of 480 motions were such repeats (their ends are duplicate subgoals)."""
        key = (node.index, kept, sign)
        seen = self._followed.get(key)
        if seen is not None:
            t_seen, m_seen = seen
            full = (len(m_seen.path_theta) + 1) * self.follower.s.step_rad
            if m_seen.event != "travel" and travel >= t_seen >= full:
                return copy.deepcopy(m_seen)
        motion = self.follower.follow(kept, node.q, sign, travel, self.goal)
        self._followed[key] = (travel, copy.deepcopy(motion))  # before make_subgoal closes its end in place
        return motion

    def _release(self, node: Subgoal, rng: np.random.Generator, failures: Counter, events: Counter) -> SimMotion | None:
        """A simulated caging release from ``node``, or None (why: in ``failures``)."""
        action = self.draw_sim(node, rng, failures, kind="release")
        if action is None:
            return None
        return self._simulated(node, action, failures, events)

    def _simulated(self, node: Subgoal, action: SimAction, failures: Counter, events: Counter) -> SimMotion | None:
        """Simulate ``action`` from ``node``: the motion if it moved the object into a closable state."""
        motion = self.sim.run(node.q, self.closed(node), action)
        events[motion.event] += 1
        if motion.event not in SIM_KINDS.values():
            failures[motion.event] += 1
            return None
        if motion.travel < 1e-3:
            failures["sim_no_change"] += 1
            return None
        return motion

    def _outcome(self, node: Subgoal, motion: Motion | SimMotion) -> tuple[str, str, float]:
        """(event, detail, turn of the object toward the goal orientation (rad, < 0: away)) of one motion."""
        want = self.goal.pose[2] - node.q[4]
        want = (want + np.pi) % (2 * np.pi) - np.pi
        turned = float(motion.q_end[4] - node.q[4])
        detail = getattr(motion, "detail", "") if motion.event in ("joint_limit", "slide_off") else ""
        if isinstance(motion, Motion) and motion.event == "slide_off":
            detail = f"kept contact {detail} reached its edge's end"
        return motion.event, detail, float(np.sign(want)) * turned

    # ------------------------------------------------------------------------------------------ diagnostics
    def failure_message(self, net: Network) -> str:
        cfg = self.cfg
        budget = []
        if self.subgoals_made >= cfg.max_subgoals:
            budget.append(f"max_subgoals={cfg.max_subgoals}")
        if net.expansions >= cfg.max_expansions:
            budget.append(f"max_expansions={cfg.max_expansions}")
        if net.elapsed_s > cfg.max_time_s:
            budget.append(f"max_time_s={cfg.max_time_s}")
        near = sorted(net.subgoals, key=lambda n: n.goal_distance)[:5]
        best = near[0]
        pos_err, ang_err = self.goal.error(best.q)
        children: Counter = Counter()
        for s in net.subgoals:
            if s.parent in {n.index for n in near} and s.motion is not None:
                children[s.motion.event] += 1
        blocking = {k: v for k, v in net.events.items() if k in (*BLOCKING_EVENTS, "equilibrium_lost")}
        reached_but_few_swaps = [s for s in net.subgoals if s.goal_distance <= 1.0]
        trees = ""
        if net.trees > 1:
            trees = f"; {net.trees} trees of up to {cfg.restart_subgoals} subgoals, the last one below"
        lines = [
            f"no plan from G_init to G_goal within the budget ({', '.join(budget) or 'budget'}; seed {cfg.seed}"
            f"{trees}).",
            f"explored: {len(net.subgoals)} subgoals in {net.n_states()} contact states from "
            f"{net.expansions} "
            f"expansions in {net.elapsed_s:.1f} s; motions ended by {dict(net.events)}; "
            f"motions that could not start: {dict(net.start_failures)}.",
            f"closest subgoal #{best.index}: object {pos_err * 1e3:.1f} mm and {np.rad2deg(ang_err):.1f} deg "
            f"from the goal (normalised distance {best.goal_distance:.2f}), contacts "
            f"{[f.label() for f in best.touching]}.",
            f"blocking constraints along the motions: {blocking or 'none'}; motions out of the 5 subgoals "
            f"nearest the goal ended by {dict(children) or 'nothing (no startable motion)'}.",
            self.progress_diagnosis(near),
        ]
        if reached_but_few_swaps:
            lines.append(
                f"{len(reached_but_few_swaps)} subgoal(s) reached the goal pose but with fewer than the "
                f"required "
                f"{self.min_swaps} control-mode swap(s) (goal.min_swaps)."
            )
        if self.rejected:
            lines.append(
                f"{len(self.rejected)} subgoal(s) reached the goal with enough swaps but their plan was refused; "
                f"the first: {self.rejected[0]}"
            )
        lines.append("raise planner.search budgets, try another planner.search.seed, or relax the goal tolerances.")
        return "\n".join(lines)

    def progress_diagnosis(self, near: list[Subgoal]) -> str:
        """Why the search made no progress from the subgoals ``near`` the goal: which constraint stopped the
        motions that turned the object toward the goal orientation, and why the others could not start."""
        starts: Counter = Counter()
        motions: list[tuple[str, str, float]] = []
        for n in near:
            o = self.outcomes.get(n.index)
            if o is not None:
                starts.update({k: v for k, v in o.starts.items() if not k.startswith("no_travel_")})
                motions.extend(o.motions)
        best = near[0]
        need = self.goal.pose[2] - best.q[4]
        need = (need + np.pi) % (2 * np.pi) - np.pi
        direction = "counter-clockwise" if need > 0 else "clockwise"
        where = ", ".join(f"#{n.index}" for n in near)
        if not motions and not starts:
            return f"why: the subgoals nearest the goal ({where}) were never expanded; raise the budgets."
        toward = [m for m in motions if m[2] > np.deg2rad(0.05)]
        stops = Counter(
            f"{ev} ({det})" if det else ev for ev, det, turn in motions if turn > -1e-9 and ev not in FREE_EVENTS
        )
        start_text = "; ".join(f"{START_REASONS.get(k, k)} x{v}" for k, v in starts.most_common(3))
        stop_text = ", ".join(f"{k} x{v}" for k, v in stops.most_common(3))
        furthest = max((m[2] for m in toward), default=0.0)
        if not toward:
            head = (
                f"why: no motion from the subgoals nearest the goal ({where}) turns the object {direction} "
                f"(toward the goal, {np.rad2deg(abs(need)):.1f} deg still to turn)"
            )
        else:
            head = (
                f"why: from the subgoals nearest the goal ({where}) {len(toward)} of {len(motions)} motions turned "
                f"the object {direction} toward the goal, at most {np.rad2deg(furthest):.1f} deg (the closest "
                f"subgoal is {np.rad2deg(abs(need)):.1f} deg from the goal orientation)"
            )
        parts = [head]
        pos_err, ang_err = self.goal.error(best.q)
        if pos_err > self.goal.tol_p and ang_err <= self.goal.tol_o:
            off = [f.label() for f in best.touching if f.finger is None]
            parts.append(
                f"the closest subgoal has the goal orientation but lies {pos_err * 1e3:.1f} mm off, touching the "
                f"environment at {off or 'nothing'}"
            )
        if stop_text:
            parts.append(f"stopped by {stop_text}")
        if start_text:
            parts.append(f"motions that could not start there: {start_text}")
        return "; ".join(parts) + "."
