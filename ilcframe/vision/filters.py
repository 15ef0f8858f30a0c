"""What to do with frames whose markers were lost, and an optional filter over the measured poses (SPEC §1).

Lost-marker policies (``camera.estimator.lost_policy``), applied to a trial's series of frames:

- ``hold_last``:   an invalid frame repeats the last valid pose (NaN before the first one). Causal.
- ``interpolate``: linear in time between the valid frames around it (theta unwrapped), the nearest valid pose
  beyond the first/last one. Needs the later frames, so online it behaves as ``hold_last``; over a finished
  trial (what the learner reads) it interpolates.
- ``raise``:       :class:`~ilcframe.errors.MarkerLostError` naming the first invalid frame.

Constant-velocity Kalman filter (``camera.estimator.filter.kind: constant_velocity``), independently for x, y and
theta, state s = (p, v), white acceleration of spectral density q:

    s_k⁻ = F s_{k−1},  P_k⁻ = F P F^T + Q,   F = [[1, Δ], [0, 1]],  Q = q [[Δ³/3, Δ²/2], [Δ²/2, Δ]]
    K = P⁻ H^T / (H P⁻ H^T + r),  s_k = s_k⁻ + K (z_k − H s_k⁻),  P_k = (I − K H) P⁻,   H = [1, 0]

with theta's innovation wrapped into (−π, π] so the filter runs through ±π. Frames without a measurement are
predicted only. Off by default (``kind: none`` passes measurements through).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ilcframe.errors import MarkerLostError
from ilcframe.vision.config import FilterConfig


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) into (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(a), 2 * np.pi)


def unwrap_valid(theta: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """theta (M,) with the valid entries unwrapped into a continuous sequence (invalid ones untouched)."""
    out = np.array(theta, float)
    idx = np.flatnonzero(valid)
    if idx.size:
        out[idx] = np.unwrap(out[idx])
    return out


def hold_last(t: np.ndarray, pose: np.ndarray, valid: np.ndarray, reasons: list[str] | None = None) -> np.ndarray:
    """Forward-fill invalid rows of pose (M, 3) with the last valid row; NaN before the first valid one."""
    out = np.array(pose, float)
    idx = np.where(valid, np.arange(len(valid)), -1)
    last = np.maximum.accumulate(idx) if len(idx) else idx
    have = last >= 0
    out[have] = out[last[have]]
    out[~have] = np.nan
    return out


def interpolate(t: np.ndarray, pose: np.ndarray, valid: np.ndarray, reasons: list[str] | None = None) -> np.ndarray:
    """Invalid rows of pose (M, 3) linearly interpolated in t (M,) from the valid ones (nearest beyond the ends)."""
    out = np.array(pose, float)
    v = np.asarray(valid, bool)
    if not v.any():
        return np.full_like(out, np.nan)
    for j in range(3):
        out[~v, j] = np.interp(t[~v], t[v], out[v, j])
    return out


def raise_on_lost(t: np.ndarray, pose: np.ndarray, valid: np.ndarray, reasons: list[str] | None = None) -> np.ndarray:
    """pose unchanged, or MarkerLostError naming the first invalid frame."""
    bad = np.flatnonzero(~np.asarray(valid, bool))
    if bad.size:
        k = int(bad[0])
        why = reasons[k] if reasons else "markers not found"
        raise MarkerLostError(
            f"camera frame {k} at t = {t[k]:.4f} s: {why} ({bad.size} of {len(valid)} frames invalid); set "
            "camera.estimator.lost_policy to hold_last or interpolate to continue through lost frames"
        )
    return np.array(pose, float)


Policy = Callable[..., np.ndarray]
LOST_POLICY_FUNCTIONS: dict[str, Policy] = {"hold_last": hold_last, "interpolate": interpolate, "raise": raise_on_lost}


class PassThrough:
    """``filter.kind: none``: the measurement itself (None when there is none)."""

    def __init__(self, cfg: FilterConfig):
        self.cfg = cfg

    def reset(self) -> None:
        pass

    def update(self, t: float, z: np.ndarray | None) -> np.ndarray | None:
        return None if z is None else np.array(z, float)


class ConstantVelocityFilter:
    """The Kalman filter of the module docstring over (x, y, theta)."""

    def __init__(self, cfg: FilterConfig, initial_variance: float = 1e4):
        self.q = np.array([cfg.accel_noise_m_s2, cfg.accel_noise_m_s2, cfg.angular_accel_noise_rad_s2]) ** 2
        self.r = np.array([cfg.position_noise_m, cfg.position_noise_m, cfg.orientation_noise_rad]) ** 2
        self.p0 = initial_variance
        self.reset()

    def reset(self) -> None:
        self.s: np.ndarray | None = None  # (3, 2): position and velocity per axis
        self.P = np.zeros((3, 2, 2))
        self.t: float | None = None

    def _predict(self, t: float) -> None:
        assert self.s is not None and self.t is not None
        dt = t - self.t
        if dt < 0:
            raise ValueError(f"filter updates must be in time order, got t = {t} after {self.t}")
        F = np.array([[1.0, dt], [0.0, 1.0]])
        Q = np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        self.s = self.s @ F.T
        self.P = F @ self.P @ F.T + self.q[:, None, None] * Q
        self.t = t

    def update(self, t: float, z: np.ndarray | None) -> np.ndarray | None:
        """Filtered pose (3,) at time t after measurement z (3,) (None: predict only); None before any data."""
        if self.s is None:
            if z is None:
                return None
            self.s = np.c_[np.asarray(z, float), np.zeros(3)]
            self.P = np.zeros((3, 2, 2))
            self.P[:, 0, 0] = self.r
            self.P[:, 1, 1] = self.p0
            self.t = t
            return self.s[:, 0].copy()
        self._predict(t)
        if z is not None:
            innov = np.asarray(z, float) - self.s[:, 0]
            innov[2] = wrap_angle(innov[2])
            S = self.P[:, 0, 0] + self.r
            K = self.P[:, :, 0] / S[:, None]  # (3, 2)
            self.s = self.s + K * innov[:, None]
            self.P = self.P - K[:, :, None] * self.P[:, 0, None, :]
        return self.s[:, 0].copy()


FILTERS: dict[str, type] = {"none": PassThrough, "constant_velocity": ConstantVelocityFilter}


def make_filter(cfg: FilterConfig) -> PassThrough | ConstantVelocityFilter:
    return FILTERS[cfg.kind](cfg)
