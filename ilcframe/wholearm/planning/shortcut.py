"""Removing detours from the network's path: consecutive motions on one contact family become one motion.

A random tree often reaches the goal through a detour: the object slides one way along the floor, comes back,
and only then makes the contact the goal needs. While the kept contacts S and the velocity finger V stay the
same, the configuration is a function of theta_V alone (eq. 1 has a unique solution; the projection's 1-DOF
manifold), so a run of such motions from subgoal a to subgoal b can be replaced by the one monotone motion
from theta_V(a) to theta_V(b). The replacement is accepted only if, followed again from a with the same checks
as in phase 1, it ends by its travel (no event on the way) at b's configuration (max-norm within
``match_tol``); the intermediate subgoals then leave the path (they stay in the network).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ilcframe.wholearm.planning.motion import Follower, Motion
from ilcframe.wholearm.planning.network import Subgoal


def _family(s: Subgoal) -> tuple | None:
    """(kept set, V, torque) of the quasi-static motion that reached s; None for a simulated one."""
    m = s.motion
    if not isinstance(m, Motion):
        return None
    return (m.S, m.V, m.kept.tau)


def shortcut(path: list[Subgoal], follower: Follower, match_tol: float = 1e-6) -> list[Subgoal]:
    """The path with every run of same-family motions replaced by one motion where that is valid."""
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        fam = _family(path[i + 1])
        j = i + 1
        while fam is not None and j + 1 < len(path) and _family(path[j + 1]) == fam:
            j += 1
        if j > i + 1:
            merged = _merge(path[i], path[j], follower, match_tol)
            if merged is not None:
                out.append(merged)
                i = j
                continue
        out.append(path[i + 1])
        i += 1
    return out


def _merge(a: Subgoal, b: Subgoal, follower: Follower, match_tol: float) -> Subgoal | None:
    m: Motion = b.motion
    V = m.V
    d = float(b.q[V] - a.q[V])
    if abs(d) < 1e-9:
        return None
    new = follower.follow(m.kept, a.q, int(np.sign(d)), abs(d))
    if new.event != "travel" or np.max(np.abs(new.q_end - b.q)) > match_tol:
        return None
    new.path_q[-1] = b.q
    new.path_theta[-1] = b.q[V]
    return dataclasses.replace(b, parent=a.index, motion=new)
