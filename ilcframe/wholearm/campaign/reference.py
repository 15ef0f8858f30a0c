"""What the whole-arm learner and trial loop need from a plan, on the plan's time grid (SPEC §1 "Planner").

A :class:`Reference` holds, per sample t_i (i = 0 .. N-1, dt = 0.01 s in the paper's set-up):

- ``velocity_finger[i]``  0 (left) or 1 (right): which finger is velocity-controlled; the other one is the
  torque finger T = 1 - V. The roles swap where this changes (the plan's control-mode swaps);
- ``theta_V``, ``thetadot_V``  the velocity finger's joint reference (rad, rad/s), eq. 6's theta_Vd;
- ``tau_T_first``, ``tau_T_second``  the torque finger's planned torque for trials 1 and 2 (N m; eq. 9 needs two
  different ones so that the first secant exists);
- ``tau_lo``, ``tau_hi``  the planned torque range [tau_Tmin, tau_Tmax] of eqs. 2-3 (NaN where the plan has none);
- ``mode``  the manipulation mode, a :class:`~ilcframe.wholearm.mechanics.modes.ManipulationMode` as an int
  (0 quasi-static, 1 dynamic, 2 caging);
- ``constant_torque``  samples where the torque is held at one constant that is learned as one number (the
  dynamic parts and the quasi-static lead before them; the paper: the right finger from 2.47 s to 3.35 s);
- ``pose_d``  the desired object pose (x, y, theta) x_Od of eq. 8;
- ``theta_plan``  both fingers' planned joint angles (the torque finger's from eq. 1), for logs and figures;
- ``theta0``, ``pose0``  the start configuration; ``goal_pose`` the goal G_goal.

The planner's ``Plan`` is converted by :func:`ilcframe.wholearm.campaign.plan.reference_from_bundle`; this module
has no planner dependency so the learner and its tests stand alone.
"""

from __future__ import annotations

import hashlib
import itertools
from dataclasses import dataclass, fields

import numpy as np

from ilcframe.errors import PlanMismatchError
from ilcframe.wholearm.mechanics.modes import ManipulationMode
from ilcframe.wholearm.mechanics.statics import POINT_RANGE_TOL_NM

_DTYPES = {"velocity_finger": np.int64, "mode": np.int64, "constant_torque": bool}


def runs(values: np.ndarray) -> list[slice]:
    """Contiguous runs of equal values of a 1-D array (N,), as slices covering 0 .. N-1 in order."""
    v = np.asarray(values)
    if v.size == 0:
        return []
    cuts = np.flatnonzero(v[1:] != v[:-1]) + 1
    edges = np.r_[0, cuts, v.size]
    return [slice(int(a), int(b)) for a, b in itertools.pairwise(edges)]


def true_runs(mask: np.ndarray) -> list[slice]:
    """Contiguous runs where the boolean array (N,) is True."""
    m = np.asarray(mask, dtype=bool)
    return [s for s in runs(m) if m[s.start]]


@dataclass(frozen=True)
class Reference:
    """A plan sampled on its time grid (module docstring). Arrays are time-first, SI units, radians."""

    t: np.ndarray
    velocity_finger: np.ndarray
    theta_V: np.ndarray
    thetadot_V: np.ndarray
    tau_T_first: np.ndarray
    tau_T_second: np.ndarray
    tau_lo: np.ndarray
    tau_hi: np.ndarray
    mode: np.ndarray
    constant_torque: np.ndarray
    pose_d: np.ndarray
    theta_plan: np.ndarray
    theta0: np.ndarray
    pose0: np.ndarray
    goal_pose: np.ndarray
    #: where it came from (plan file, task name), for logs
    source: str = ""

    def __post_init__(self) -> None:
        n = np.asarray(self.t).shape[0]
        shapes = {"theta_plan": (n, 2), "pose_d": (n, 3), "theta0": (2,), "pose0": (3,), "goal_pose": (3,)}
        for f in fields(self):
            if f.name == "source":
                continue
            arr = np.asarray(getattr(self, f.name), dtype=_DTYPES.get(f.name, float))
            want = shapes.get(f.name, (n,))
            if arr.shape != want:
                raise PlanMismatchError(f"reference field '{f.name}' has shape {arr.shape}, expected {want}")
            object.__setattr__(self, f.name, arr)
        for name in ("t", "theta_V", "thetadot_V", "tau_T_first", "tau_T_second", "pose_d", "theta0", "pose0"):
            bad = ~np.isfinite(np.asarray(getattr(self, name), dtype=float))
            if bad.any():
                i = int(np.argwhere(bad)[0][0])
                raise PlanMismatchError(f"reference field '{name}' is not finite at index {i}; re-plan the task")
        if n < 2 or not np.all(np.diff(self.t) > 0):
            raise PlanMismatchError("reference time grid must have >= 2 strictly increasing samples")
        if not np.isin(self.velocity_finger, (0, 1)).all():
            raise PlanMismatchError("reference velocity_finger must be 0 (left) or 1 (right) at every sample")
        if not np.isin(self.mode, list(ManipulationMode)).all():
            modes = ", ".join(f"{int(m)} {m}" for m in ManipulationMode)
            raise PlanMismatchError(f"reference mode must be a manipulation mode ({modes}) at every sample")
        both = np.isfinite(self.tau_lo) & np.isfinite(self.tau_hi)
        crossed = both & (self.tau_lo > self.tau_hi)
        if np.any(self.tau_lo[crossed] - self.tau_hi[crossed] > POINT_RANGE_TOL_NM):
            i = int(np.flatnonzero(crossed & (self.tau_lo - self.tau_hi > POINT_RANGE_TOL_NM))[0])
            raise PlanMismatchError(f"reference torque range has tau_lo > tau_hi at t = {self.t[i]:.3f} s")
        if crossed.any():  # a point range crossed by round-off (within POINT_RANGE_TOL_NM): the point
            mid = 0.5 * (self.tau_lo[crossed] + self.tau_hi[crossed])
            lo, hi = self.tau_lo.copy(), self.tau_hi.copy()
            lo[crossed], hi[crossed] = mid, mid
            object.__setattr__(self, "tau_lo", lo)
            object.__setattr__(self, "tau_hi", hi)
        for s in true_runs(self.constant_torque):
            for name in ("tau_T_first", "tau_T_second"):
                seg = np.asarray(getattr(self, name))[s]
                if np.ptp(seg) > 1e-12:
                    raise PlanMismatchError(
                        f"reference {name} is not constant over the constant-torque window "
                        f"{self.t[s.start]:.3f}-{self.t[s.stop - 1]:.3f} s"
                    )
            if np.ptp(self.velocity_finger[s]) != 0:
                raise PlanMismatchError(
                    f"a constant-torque window ({self.t[s.start]:.3f}-{self.t[s.stop - 1]:.3f} s) spans a "
                    "control-mode swap; the torque finger must not change inside it"
                )

    @property
    def n(self) -> int:
        return int(self.t.shape[0])

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def torque_finger(self) -> np.ndarray:
        """(N,) the torque-controlled finger, 1 - velocity_finger."""
        return 1 - self.velocity_finger

    @property
    def switch_times(self) -> np.ndarray:
        """Times (s) of the control-mode swaps (first sample of each new velocity finger)."""
        return np.array([self.t[s.start] for s in runs(self.velocity_finger)[1:]])

    def role_segments(self) -> list[slice]:
        """Runs of constant velocity finger (between control-mode swaps)."""
        return runs(self.velocity_finger)

    def learning_segments(self) -> list[slice]:
        """Runs of constant (velocity finger, mode, constant-torque flag): where one learning rule applies."""
        key = self.velocity_finger * 8 + self.mode * 2 + self.constant_torque.astype(int)
        return runs(key)

    def digest(self) -> str:
        """sha256 of every array (not ``source``): identifies the reference a memory was learned on."""
        h = hashlib.sha256()
        for f in fields(self):
            if f.name != "source":
                a = np.ascontiguousarray(getattr(self, f.name))
                h.update(f.name.encode())
                h.update(str(a.dtype).encode())
                h.update(a.tobytes())
        return h.hexdigest()
