"""Time grids, sampled signals and the record of one trial.

Arrays are time-first: a signal sampled at N instants with n channels has shape (N, n); a scalar signal (N,).
A :class:`TrialRecord` is what an experiment returns from one episode and what ``ilcframe.recording`` writes
to MCAP; the learner reads its arrays to compute the next feedforward.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


def time_grid(duration: float, dt: float) -> np.ndarray:
    """Sample instants 0, dt, ..., duration (inclusive when duration is a multiple of dt), shape (N,)."""
    if dt <= 0 or duration <= 0:
        raise ValueError(f"time_grid needs duration > 0 and dt > 0, got duration={duration}, dt={dt}")
    n = round(duration / dt) + 1
    return np.arange(n) * dt


@dataclass
class CameraFrame:
    """One encoded camera image captured during a trial (for logs; the learner never reads it)."""

    t: float  # capture time, s
    data: bytes  # encoded image bytes
    format: str = "jpeg"  # "jpeg" or "png"
    frame_id: str = "camera"


@dataclass
class TrialRecord:
    """Everything one trial produced.

    t:        (N,) sample times, s.
    signals:  named time-first arrays, each (N,) or (N, n): e.g. ``desired``, ``actual``, ``measured``,
              ``command``, ``feedforward``, ``error``. Every array's first axis has length N.
    metrics:  scalar per-trial metrics (name -> float), e.g. ``rms_joint_error_rad``.
    status:   "ok", or "failed" when the trial hit a fault (object dropped, ...); ``info['fault']`` says why.
    info:     JSON-serialisable extras (units, channel names, fault description).
    frames:   optional decimated camera frames.
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    metrics: dict[str, float]
    status: str = "ok"
    info: dict[str, Any] = field(default_factory=dict)
    frames: list[CameraFrame] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float)
        if self.t.ndim != 1:
            raise ValueError(f"TrialRecord.t must be 1-D (N,), got shape {self.t.shape}")
        n = self.t.shape[0]
        for name, arr in self.signals.items():
            arr = np.asarray(arr)
            if arr.ndim == 0 or arr.shape[0] != n:
                raise ValueError(f"TrialRecord signal '{name}' has shape {arr.shape}; its first axis must be N={n}")
            self.signals[name] = arr
        if self.status not in ("ok", "failed"):
            raise ValueError(f"TrialRecord.status must be 'ok' or 'failed', got {self.status!r}")
        self.metrics = {k: float(v) for k, v in self.metrics.items()}
