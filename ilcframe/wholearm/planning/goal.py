"""The goal test of the search: how far a configuration's object pose lies from G_goal, in tolerances."""

from __future__ import annotations

import numpy as np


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
