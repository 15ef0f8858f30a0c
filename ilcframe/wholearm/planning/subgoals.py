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
nearest the goal (:mod:`ilcframe.wholearm.planning.diagnosis`; its ``report`` attribute holds the same as data).
The motions drawn at a subgoal are :mod:`ilcframe.wholearm.planning.primitives`'; the search logs a progress line
every ``PROGRESS_EVERY_S``.
"""

from __future__ import annotations

import copy
import logging
import time
from collections import Counter
from collections.abc import Callable

import numpy as np

from ilcframe.errors import InfeasiblePlanError
from ilcframe.wholearm.mechanics.contacts import contact_state, detect_contacts
from ilcframe.wholearm.mechanics.scene import scene_of
from ilcframe.wholearm.planning.config import SearchConfig
from ilcframe.wholearm.planning.diagnosis import failure_message, failure_report
from ilcframe.wholearm.planning.dynamic import SIM_KINDS, SimAction, SimMotion, SimSettings, TransitionSimulator
from ilcframe.wholearm.planning.features import Feature, split
from ilcframe.wholearm.planning.goal import GoalTest
from ilcframe.wholearm.planning.mechanics import Mechanics
from ilcframe.wholearm.planning.motion import Follower, Kept, Motion, MotionSettings
from ilcframe.wholearm.planning.network import Network, Outcomes, Subgoal, path_to
from ilcframe.wholearm.planning.primitives import MotionPrimitives

log = logging.getLogger(__name__)
#: a goal-biased expansion starts from one of this many subgoals nearest the goal
GOAL_BIAS_POOL = 5
#: a search reports its progress (subgoals, contact states, nearest goal distance) this often (s)
PROGRESS_EVERY_S = 5.0


def motion_settings(cfg: SearchConfig) -> MotionSettings:
    """The motion settings of a search config (radians inside)."""
    return MotionSettings(
        step_rad=np.deg2rad(cfg.step_deg),
        event_tol_rad=np.deg2rad(cfg.event_tol_deg),
        penetration_tol_m=cfg.penetration_tol_m,
    )


class SubgoalSearch(MotionPrimitives):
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
        sim = TransitionSimulator(
            mech,
            SimSettings(dt=dt, max_settle_s=cfg.sim_max_settle_s, penetration_tol_m=cfg.penetration_tol_m),
        )
        super().__init__(mech, cfg.for_task(min_swaps), goal, sim, Follower(mech, motion_settings(cfg)))
        self.accept = accept
        self.min_swaps = min_swaps
        self.clock = clock
        self.hold_s = hold_s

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
        next_report = t0 + PROGRESS_EVERY_S
        while goal_index is None:
            if self.clock() >= next_report:
                next_report += PROGRESS_EVERY_S
                self._progress(nodes, expansions, t0)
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
            message = failure_message(self, net)
            err = InfeasiblePlanError(message)
            err.report = failure_report(self, net, message)
            raise err
        log.info(
            "phase 1: goal reached after %d expansions, %d subgoals, %.2f s",
            expansions,
            len(nodes),
            net.elapsed_s,
        )
        return net

    def _progress(self, nodes: list[Subgoal], expansions: int, t0: float) -> None:
        best = min(nodes, key=lambda n: n.goal_distance)
        pos, ang = self.goal.error(best.q)
        log.info(
            "search %.0f s of %.0f: %d subgoals, %d contact states, %d expansions; nearest the goal #%d: "
            "%.1f mm, %.1f deg off (%d of %d swaps)",
            self.clock() - t0,
            self.cfg.max_time_s,
            len(nodes),
            len({n.state for n in nodes}),
            expansions,
            best.index,
            pos * 1e3,
            np.rad2deg(ang),
            best.swaps,
            self.min_swaps,
        )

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
