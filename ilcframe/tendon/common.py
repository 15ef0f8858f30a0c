"""Pieces shared by the tendon-finger experiments (SPEC §3): the tap task, its cost, per-trial metrics and records.

The tap: from theta_0 = (150°, 90°, 18°) to theta_T = (210°, 45°, 15°) (relative joint angles; SPEC §3 gives them as
5pi/6, pi/2, pi/10 and 7pi/6, pi/4, pi/12) in 0.42 s, starting at rest with slack tendons (F = 0); the target
state is eta = (theta_T, 0, 0). Metrics of one trial with joint angles theta_k, k = 0..N, and commands u_k:

    terminal_error_rad   = || theta_N - theta_T ||                    (norm over the three joints)
    rms_joint_error_rad  = sqrt( mean_{k, j} (theta_kj - theta_Tj)^2 )  (distance to the target posture over the
                                                                       episode: small when the tap converges fast)
    control_effort       = sum_k ||u_k||^2 dt                            (N^2 s)
    terminal_error_<joint>_rad = theta_Nj - theta_Tj  (signed),   success = 1 if every |theta_Nj - theta_Tj| < tol
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ilcframe.errors import ConfigError
from ilcframe.experiment import check
from ilcframe.signals import TrialRecord
from ilcframe.tendon.cost import QuadraticCost
from ilcframe.tendon.params import JOINTS, TENDONS
from ilcframe.tendon.sim import SimResult

METRICS = {
    "terminal_error_rad": "norm over the 3 joints of theta(T) - theta_T at the end of the tap, rad",
    "rms_joint_error_rad": "RMS over the episode and the joints of theta(t) - theta_T, rad",
    "control_effort": "sum over the steps of |u|^2 dt, N^2 s",
    "terminal_error_mcp_rad": "signed MCP error theta_1(T) - theta_T1, rad",
    "terminal_error_pip_rad": "signed PIP error theta_2(T) - theta_T2, rad",
    "terminal_error_dip_rad": "signed DIP error theta_3(T) - theta_T3, rad",
    "success": "1 when every joint ends within task.success_tol_rad of its target, else 0",
    "cost": "the controller's own cost J of the executed trajectory (its Q, Q_T, R), dimensionless",
}


@dataclass(frozen=True)
class TapTask:
    """The tap (SPEC §3): start and target joint angles in degrees, duration, success tolerance."""

    theta0_deg: list[float] = field(default_factory=lambda: [150.0, 90.0, 18.0])
    target_deg: list[float] = field(default_factory=lambda: [210.0, 45.0, 15.0])
    duration_s: float = 0.42
    success_tol_rad: float = 0.1

    def __post_init__(self) -> None:
        check(len(self.theta0_deg) == 3, "theta0_deg", "needs 3 angles (MCP, PIP, DIP)")
        check(len(self.target_deg) == 3, "target_deg", "needs 3 angles (MCP, PIP, DIP)")
        check(self.duration_s > 0, "duration_s", "must be > 0")
        check(self.success_tol_rad > 0, "success_tol_rad", "must be > 0")

    @property
    def theta0(self) -> np.ndarray:
        return np.radians(np.asarray(self.theta0_deg, dtype=float))

    @property
    def target(self) -> np.ndarray:
        return np.radians(np.asarray(self.target_deg, dtype=float))

    @property
    def x0(self) -> np.ndarray:
        """(13,) start state: at rest, slack tendons."""
        return np.concatenate([self.theta0, np.zeros(10)])

    @property
    def eta(self) -> np.ndarray:
        """(13,) target state (theta_T, 0, 0)."""
        return np.concatenate([self.target, np.zeros(10)])

    def n_steps(self, dt: float) -> int:
        n = round(self.duration_s / dt)
        if not math.isclose(n * dt, self.duration_s, rel_tol=1e-9, abs_tol=1e-12):
            raise ConfigError("controller.dt", f"task.duration_s = {self.duration_s} is not a multiple of dt = {dt}")
        return n


@dataclass(frozen=True)
class CostConfig:
    """The controller's cost (SPEC §3 eqs. 10–11): diagonals of Q and Q_T (13 each) and R = r I_7."""

    dt: float = 0.01
    q: list[float] = field(default_factory=lambda: [0.0] * 13)
    q_terminal: list[float] = field(default_factory=lambda: [0.0] * 13)
    r: float = 1.0

    def __post_init__(self) -> None:
        check(self.dt > 0, "dt", "must be > 0")
        check(len(self.q) == 13, "q", f"needs the 13 diagonal entries of Q, got {len(self.q)}")
        check(
            len(self.q_terminal) == 13,
            "q_terminal",
            f"needs the 13 diagonal entries of Q_T, got {len(self.q_terminal)}",
        )
        check(min(self.q) >= 0 and min(self.q_terminal) >= 0, "q", "Q and Q_T must be >= 0")
        check(self.r > 0, "r", "must be > 0")


def make_cost(c: CostConfig, task: TapTask) -> QuadraticCost:
    return QuadraticCost(
        q=np.asarray(c.q), q_terminal=np.asarray(c.q_terminal), r=np.full(7, float(c.r)), target=task.eta, dt=c.dt
    )


def tap_metrics(res: SimResult, task: TapTask, cost: QuadraticCost, dt: float) -> dict[str, float]:
    """The per-trial metrics (module docstring) of a single-trajectory simulation result."""
    X, U = res.X[:, 0], res.U[:, 0]
    err = X[:, :3] - task.target
    end = err[-1]
    return {
        "terminal_error_rad": float(np.linalg.norm(end)),
        "rms_joint_error_rad": float(np.sqrt(np.mean(err**2))),
        "control_effort": float(np.sum(U**2) * dt),
        "terminal_error_mcp_rad": float(end[0]),
        "terminal_error_pip_rad": float(end[1]),
        "terminal_error_dip_rad": float(end[2]),
        "success": float(np.all(np.abs(end) < task.success_tol_rad)),
        "cost": float(cost.total(X, U)),
    }


def pad_last(U: np.ndarray) -> np.ndarray:
    """(N, m) commands -> (N+1, m) by repeating the last row (a record's signals share the state's time axis)."""
    return np.concatenate([U, U[-1:]], 0)


def tap_record(
    res: SimResult, task: TapTask, metrics: dict[str, float], info: dict, extra: dict | None = None
) -> TrialRecord:
    """The TrialRecord of one tap: theta, thetadot, tension, command, error (= theta_T - theta) and ``extra``."""
    X = res.X[:, 0]
    signals = {
        "theta": X[:, :3],
        "thetadot": X[:, 3:6],
        "tension": X[:, 6:],
        "command": pad_last(res.U[:, 0]),
        "target": np.broadcast_to(task.target, (X.shape[0], 3)).copy(),
        "error": task.target - X[:, :3],
    }
    signals.update(extra or {})
    joints, tendons = list(JOINTS), list(TENDONS)
    units = {"theta": "rad", "thetadot": "rad/s", "tension": "N", "command": "N", "target": "rad", "error": "rad"}
    names = {
        "theta": joints,
        "thetadot": joints,
        "tension": tendons,
        "command": tendons,
        "target": joints,
        "error": joints,
    }
    for key in extra or {}:
        units.setdefault(key, "N" if signals[key].shape[-1] == 7 else "rad")
        names.setdefault(key, tendons if signals[key].shape[-1] == 7 else joints)
    info = {
        "units": units,
        "channel_names": names,
        "note": "command[N] repeats command[N-1] (zero-order hold; not applied)",
        **info,
    }
    return TrialRecord(t=res.t, signals=signals, metrics=metrics, info=info)
