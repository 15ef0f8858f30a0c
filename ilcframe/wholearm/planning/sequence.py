"""The contact-state sequence of a plan: the path through the network, cut into runs of one velocity finger.

SPEC §1 "Planner": the control modes between consecutive subgoals are those the rank rule (eqs. 4-5) gave each
motion; a *control-mode swap* is a subgoal where the velocity finger changes. Phase 2 gives the velocity finger one
rest-to-rest quintic per *run*: the longest stretch of consecutive quasi-static motions with the same velocity
finger and the same direction of theta_V (a reversal also needs a stop). A simulated transition (dynamic push
or caging release) is a run of its own with the timing of its simulation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.wholearm.planning.dynamic import SimMotion
from ilcframe.wholearm.planning.motion import Motion
from ilcframe.wholearm.planning.network import Subgoal


@dataclass(frozen=True)
class Run:
    """Edges ``edges`` (indices into the path's motions, 1-based like the subgoals they reach) driven by
    finger V.

    ``kind``: "quasi-static" or the simulated kind ("dynamic" / "caging"); ``theta_start`` / ``theta_end`` the
    velocity finger's angle at its ends (rad); ``swap`` True if V differs from the previous run's (for the
    first run: from the task's initial velocity finger); ``cost`` its share of the quintic time (quasi-static
    runs).
    """

    edges: tuple[int, ...]
    V: int
    kind: str
    theta_start: float
    theta_end: float
    swap: bool
    cost: float


@dataclass(frozen=True)
class Sequence:
    """The path (subgoals s_0..s_K; motion k leads from s_{k-1} to s_k) and its runs."""

    path: tuple[Subgoal, ...]
    runs: tuple[Run, ...]

    @property
    def motions(self) -> tuple[Motion | SimMotion, ...]:
        """motions[k - 1] leads to path[k]."""
        return tuple(s.motion for s in self.path[1:])  # type: ignore[misc]

    @property
    def n_swaps(self) -> int:
        """The control-mode swaps along the path."""
        return sum(r.swap for r in self.runs)

    def swap_subgoals(self) -> list[int]:
        """Path indices of the subgoals at which the velocity finger changes (the control-mode swaps)."""
        return [r.edges[0] - 1 for r in self.runs if r.swap]


def _sign(m: Motion) -> int:
    return int(np.sign(m.path_theta[-1] - m.path_theta[0]))


def build_sequence(path: list[Subgoal], V0: int, rotation_weight: float = 1.0) -> Sequence:
    """Cut a path (G_init .. goal, e.g. ``network.path()`` after :func:`~ilcframe.wholearm.planning.shortcut.shortcut`)
    into runs. ``rotation_weight`` weights the object's rotation (rad) against the velocity finger's (rad) in
    each run's cost (its share of the quintic time)."""
    path = tuple(path)
    runs: list[Run] = []
    prev_V = V0
    k = 1
    while k < len(path):
        m = path[k].motion
        V = path[k].velocity_finger
        swap = V != prev_V
        if isinstance(m, SimMotion):
            runs.append(Run((k,), V, m.event, float(m.theta_v_cmd[0]), float(m.theta_v_cmd[-1]), swap, 0.0))
            prev_V, k = V, k + 1
            continue
        edges = [k]
        sign = _sign(m)
        while k + 1 < len(path):
            n = path[k + 1].motion
            if isinstance(n, SimMotion) or path[k + 1].velocity_finger != V or _sign(n) != sign:
                break
            k += 1
            edges.append(k)
        first, last = path[edges[0]].motion, path[edges[-1]].motion
        rotation = sum(abs(path[e].motion.path_q[-1, 4] - path[e].motion.path_q[0, 4]) for e in edges)
        cost = abs(last.path_theta[-1] - first.path_theta[0]) + rotation_weight * rotation
        runs.append(
            Run(
                tuple(edges),
                V,
                "quasi-static",
                float(first.path_theta[0]),
                float(last.path_theta[-1]),
                swap,
                cost,
            )
        )
        prev_V, k = V, k + 1
    return Sequence(path, tuple(runs))
