"""Polynomial trajectory segments with analytic derivatives, and their concatenation.

Quintic (zero velocity and acceleration at both ends, SPEC §1 "Planner" phase 2):

    q(t) = q0 + (q1 - q0) s(tau),   tau = (t - t0) / T,   s = 10 tau^3 - 15 tau^4 + 6 tau^5
    qd   = (q1 - q0) s'(tau) / T,   qdd = (q1 - q0) s''(tau) / T^2,   s' = 30 tau^2 (1 - tau)^2

Cubic with given end velocities v0, v1 (zero by default; SPEC §2's fingertip paths):

    q(t) = a0 + a1 (t - t0) + a2 (t - t0)^2 + a3 (t - t0)^3,
    a0 = q0, a1 = v0, a2 = (3 (q1 - q0) / T - 2 v0 - v1) / T, a3 = (-2 (q1 - q0) / T + v0 + v1) / T^2

A hold keeps q constant. Values are vectors (n,) for n joints (a scalar becomes (1,)); evaluation on a time grid
t (N,) returns time-first arrays q, qd, qdd of shape (N, n). Outside a segment's interval it is clamped to its end.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Segment:
    """A polynomial segment on [t0, t0 + duration]; ``coeffs`` (4 or 6, n) in powers of (t - t0)."""

    t0: float
    duration: float
    coeffs: np.ndarray

    @property
    def t1(self) -> float:
        return self.t0 + self.duration

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = np.clip(np.asarray(t, dtype=float) - self.t0, 0.0, self.duration)[:, None]
        c = self.coeffs
        p = np.arange(c.shape[0])
        pw = s[..., None] ** p  # (N, 1, deg+1)
        q = np.einsum("nip,pj->nj", pw, c)
        dc = c[1:] * p[1:, None]
        qd = np.einsum("nip,pj->nj", pw[..., :-1], dc)
        ddc = dc[1:] * p[1:-1, None]
        qdd = np.einsum("nip,pj->nj", pw[..., :-2], ddc)
        # clamped outside the interval: the position holds, the rates are zero
        outside = ((np.asarray(t) < self.t0) | (np.asarray(t) > self.t1))[:, None]
        return q, np.where(outside, 0.0, qd), np.where(outside, 0.0, qdd)


def _vec(x) -> np.ndarray:
    return np.atleast_1d(np.asarray(x, dtype=float))


def quintic(q0, q1, t0: float, duration: float) -> Segment:
    """Rest-to-rest quintic from q0 to q1 over ``duration`` s (zero velocity and acceleration at both ends)."""
    if duration <= 0:
        raise ValueError(f"quintic: duration must be > 0, got {duration}")
    q0, q1 = _vec(q0), _vec(q1)
    d = q1 - q0
    T = duration
    coeffs = np.zeros((6, d.size))
    coeffs[0] = q0
    coeffs[3] = 10 * d / T**3
    coeffs[4] = -15 * d / T**4
    coeffs[5] = 6 * d / T**5
    return Segment(t0, duration, coeffs)


def cubic(q0, q1, t0: float, duration: float, v0=0.0, v1=0.0) -> Segment:
    """Cubic from (q0, v0) to (q1, v1) over ``duration`` s."""
    if duration <= 0:
        raise ValueError(f"cubic: duration must be > 0, got {duration}")
    q0, q1 = _vec(q0), _vec(q1)
    v0 = np.broadcast_to(_vec(v0), q0.shape)
    v1 = np.broadcast_to(_vec(v1), q0.shape)
    T = duration
    coeffs = np.stack([q0, v0, (3 * (q1 - q0) / T - 2 * v0 - v1) / T, (-2 * (q1 - q0) / T + v0 + v1) / T**2])
    return Segment(t0, duration, coeffs)


def hold(q, t0: float, duration: float) -> Segment:
    """Stay at q for ``duration`` s."""
    if duration <= 0:
        raise ValueError(f"hold: duration must be > 0, got {duration}")
    return Segment(t0, duration, _vec(q)[None, :].copy())


@dataclass(frozen=True)
class PiecewiseTrajectory:
    """Consecutive segments; each must start where the previous ended (time and position)."""

    segments: tuple[Segment, ...]

    def __post_init__(self) -> None:
        if not self.segments:
            raise ValueError("PiecewiseTrajectory needs at least one segment")
        for i, (a, b) in enumerate(zip(self.segments[:-1], self.segments[1:], strict=False)):
            if not np.isclose(a.t1, b.t0, atol=1e-12):
                raise ValueError(f"segment {i + 1} starts at t={b.t0}, but segment {i} ends at t={a.t1}")
            qa = a.evaluate(np.array([a.t1]))[0][0]
            qb = b.evaluate(np.array([b.t0]))[0][0]
            if not np.allclose(qa, qb, atol=1e-9):
                raise ValueError(f"segment {i + 1} starts at q={qb}, but segment {i} ends at q={qa}")

    @property
    def t0(self) -> float:
        return self.segments[0].t0

    @property
    def t1(self) -> float:
        return self.segments[-1].t1

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        ends = np.array([s.t1 for s in self.segments])
        idx = np.minimum(np.searchsorted(ends, t, side="left"), len(self.segments) - 1)
        n = self.segments[0].coeffs.shape[1]
        q, qd, qdd = (np.empty((t.size, n)) for _ in range(3))
        for i, seg in enumerate(self.segments):
            m = idx == i
            if m.any():
                q[m], qd[m], qdd[m] = seg.evaluate(t[m])
        return q, qd, qdd


def concatenate(segments: Sequence[Segment]) -> PiecewiseTrajectory:
    return PiecewiseTrajectory(tuple(segments))
