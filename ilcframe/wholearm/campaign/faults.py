"""Detecting a dropped or ejected object during a whole-arm trial, from the camera alone.

The monitor sees what a lab's safety check would: the camera's delivered measurements (timestamped, with the
latency) and the plan. A trial is failed and stopped at the first of

- *ejected*: the measured object origin leaves the workspace box ``faults.workspace_x_m`` x ``workspace_y_m``;
- *dropped*: the measured origin is more than ``faults.max_deviation_m`` from the planned one at the frame's
  capture time (the object fell out of the grasp or off the palm);
- *lost*: no valid camera frame for ``faults.max_lost_s`` (the object left the view or is hidden), or the camera
  raised :class:`~ilcframe.errors.MarkerLostError` under ``lost_policy: raise``.

A failed trial is returned with ``status="failed"`` and ``info["fault"]``; the trial manager ledgers it and keeps
the last good memory (``campaign.fault_policy`` decides whether the campaign continues).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.wholearm.campaign.config import FaultConfig


@dataclass(frozen=True)
class Fault:
    """What went wrong (``kind``: ejected / dropped / lost), when (s) and a sentence for the ledger."""

    kind: str
    t: float
    message: str


class FaultMonitor:
    """Checks each delivered camera measurement against the workspace and the plan (module docstring).

    t_plan (N,), xy_plan (N, 2): the planned object origin.
    """

    def __init__(self, cfg: FaultConfig, t_plan: np.ndarray, xy_plan: np.ndarray):
        self.cfg = cfg
        self.t_plan, self.xy_plan = t_plan, xy_plan
        self.reset()

    def reset(self) -> None:
        self.last_valid_t: float | None = None

    def check(self, t: float, t_capture: float | None, pose: np.ndarray | None, valid: bool) -> Fault | None:
        """At time t (s) with the newest delivered measurement (capture time, pose (3,), valid) or None."""
        c = self.cfg
        if valid and pose is not None:
            self.last_valid_t = t
            x, y = float(pose[0]), float(pose[1])
            if not (c.workspace_x_m[0] <= x <= c.workspace_x_m[1] and c.workspace_y_m[0] <= y <= c.workspace_y_m[1]):
                return Fault(
                    "ejected",
                    t,
                    f"object ejected: measured at ({x:.3f}, {y:.3f}) m at t = {t_capture:.3f} s, outside the "
                    f"workspace x {list(c.workspace_x_m)} m, y {list(c.workspace_y_m)} m (faults.workspace_*)",
                )
            want = np.array([np.interp(t_capture, self.t_plan, self.xy_plan[:, j]) for j in range(2)])
            dev = float(np.hypot(x - want[0], y - want[1]))
            if dev > c.max_deviation_m:
                return Fault(
                    "dropped",
                    t,
                    f"object dropped: measured {dev * 1e3:.1f} mm from its planned position at t = "
                    f"{t_capture:.3f} s (faults.max_deviation_m = {c.max_deviation_m} m)",
                )
            return None
        since = self.last_valid_t if self.last_valid_t is not None else 0.0
        if t - since > c.max_lost_s:
            return Fault(
                "lost",
                t,
                f"object lost: no valid camera frame for {t - since:.3f} s at t = {t:.3f} s "
                f"(faults.max_lost_s = {c.max_lost_s} s)",
            )
        return None
