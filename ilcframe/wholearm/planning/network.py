"""The subgoal network's data: subgoals, what their expansions did, the grown network (SPEC §1 "Planner").

A subgoal keeps the motion that reached it, so the network is a tree rooted at G_init and the path to any
subgoal is unique (:func:`path_to`).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ilcframe.errors import InfeasiblePlanError
from ilcframe.wholearm.planning.dynamic import SimMotion
from ilcframe.wholearm.planning.mechanics import Features
from ilcframe.wholearm.planning.motion import Motion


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

    def stats(self) -> dict[str, Any]:
        """What the search did, as a plan file and ``plan_failed.json`` record it."""
        return {
            "subgoals": len(self.subgoals),
            "trees": self.trees,
            "contact_states": self.n_states(),
            "expansions": self.expansions,
            "elapsed_s": self.elapsed_s,
            "events": dict(self.events),
            "start_failures": dict(self.start_failures),
        }


def path_to(subgoals: list[Subgoal], index: int) -> list[Subgoal]:
    """The tree's path from G_init to subgoal ``index``."""
    out: list[Subgoal] = []
    i: int | None = index
    while i is not None:
        out.append(subgoals[i])
        i = subgoals[i].parent
    return out[::-1]
