"""What a failed search explored and why it made no progress: the message of its
:class:`~ilcframe.errors.InfeasiblePlanError` and the ``plan_failed.json`` report (docs/planner.md "When no plan
is found").

The message names the budget that ran out, the subgoals, contact states and expansions explored, how the
motions ended (events) and why others could not start, the closest subgoal, and a ``why:`` line about the 5
subgoals nearest the goal: the turn still needed and its direction, how far motions from there turned the object
that way, which constraint stopped them, why others could not start. The report holds the same as data, with
the network and the path to the closest subgoal, for the failure figures.
"""

from __future__ import annotations

from collections import Counter
from typing import TYPE_CHECKING, Any

import numpy as np

from ilcframe.wholearm.planning.motion import BLOCKING_EVENTS
from ilcframe.wholearm.planning.network import Network, Subgoal, path_to

if TYPE_CHECKING:
    from ilcframe.wholearm.planning.subgoals import SubgoalSearch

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


def failure_message(self: SubgoalSearch, net: Network) -> str:
    """The message of a failed search: budget, what was explored, the closest subgoal, what blocked it."""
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
        f"no plan from G_init to G_goal within the budget ({', '.join(budget) or 'budget'}; seed {cfg.seed}{trees}).",
        f"explored: {len(net.subgoals)} subgoals in {net.n_states()} contact states from "
        f"{net.expansions} "
        f"expansions in {net.elapsed_s:.1f} s; motions ended by {dict(net.events)}; "
        f"motions that could not start: {dict(net.start_failures)}.",
        f"closest subgoal #{best.index}: object {pos_err * 1e3:.1f} mm and {np.rad2deg(ang_err):.1f} deg "
        f"from the goal (normalised distance {best.goal_distance:.2f}), contacts "
        f"{[f.label() for f in best.touching]}.",
        f"blocking constraints along the motions: {blocking or 'none'}; motions out of the 5 subgoals "
        f"nearest the goal ended by {dict(children) or 'nothing (no startable motion)'}.",
        progress_diagnosis(self, near),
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


def progress_diagnosis(self: SubgoalSearch, near: list[Subgoal]) -> str:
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


def why_line(message: str) -> str | None:
    """The named reason of a failed search's message (its "why:" line), None if it has none."""
    return next((x[len("why: ") :] for x in message.splitlines() if x.startswith("why: ")), None)


def failure_report(self: SubgoalSearch, net: Network, message: str) -> dict[str, Any]:
    """``plan_failed.json``'s search part: the diagnosis as data, the network, the path to the closest subgoal."""
    near = sorted(net.subgoals, key=lambda n: n.goal_distance)[:5]
    best = near[0]
    pos_err, ang_err = self.goal.error(best.q)
    return {
        "message": message,
        "why": why_line(message),
        "search": net.stats(),
        "closest": {
            "network_index": best.index,
            "position_error_m": pos_err,
            "orientation_error_deg": float(np.rad2deg(ang_err)),
            "goal_distance": best.goal_distance,
            "swaps": best.swaps,
            "contacts": [f.label() for f in best.touching],
        },
        "nearest": [n.index for n in near],
        "path_to_closest": path_to(net.subgoals, best.index),
        "network": net.subgoals,
    }
