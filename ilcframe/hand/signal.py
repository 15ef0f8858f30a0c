"""Signals tabulated on a uniform time grid and read back by interpolation (hot path of the ODE right-hand sides).

A :class:`UniformSignal` holds values v_k (N, ...) at t_k = t0 + k dt and returns, at any t in [t_k, t_k+1] with
s = (t - t_k)/dt, the cubic Hermite interpolant

    v(t) = h00(s) v_k + h10(s) dt m_k + h01(s) v_k+1 + h11(s) dt m_k+1,

with slopes m_k from second-order finite differences (``np.gradient``), or the linear interpolant
(``kind="linear"``); values are held constant outside the grid. The cubic is C^1: an adaptive ODE solver
integrating through a C^0 (linear) table must shorten its steps at every sample, where the input's slope jumps
(measured: 3-4x more evaluations with a learned feedforward), the cubic removes that.
"""

from __future__ import annotations

import numpy as np


class UniformSignal:
    """values (N, ...) sampled at t0 + k dt; ``sig(t)`` -> values[...] interpolated at scalar t."""

    def __init__(self, t0: float, dt: float, values: np.ndarray, kind: str = "cubic"):
        v = np.asarray(values, float)
        if v.ndim < 1 or v.shape[0] < 2:
            raise ValueError(f"UniformSignal needs at least 2 samples on its first axis, got shape {v.shape}")
        if dt <= 0:
            raise ValueError(f"UniformSignal needs dt > 0, got {dt}")
        self.t0 = float(t0)
        self.dt = float(dt)
        self.values = v
        if kind not in ("cubic", "linear"):
            raise ValueError(f"UniformSignal kind must be 'cubic' or 'linear', got {kind!r}")
        self.kind = kind
        self._slope = np.diff(v, axis=0)
        # Hermite form on [t_k, t_k+1]: v = v_k + s (d_k + s (c2_k + s c3_k)) with d = dt m_k
        d = np.gradient(v, axis=0, edge_order=2) if v.shape[0] > 2 else np.repeat(self._slope, 2, axis=0)
        d0, d1 = d[:-1], d[1:]
        self._c1 = d0 if kind == "cubic" else self._slope
        self._c2 = 3 * self._slope - 2 * d0 - d1 if kind == "cubic" else np.zeros_like(self._slope)
        self._c3 = d0 + d1 - 2 * self._slope if kind == "cubic" else np.zeros_like(self._slope)
        self._last = v.shape[0] - 1

    @property
    def t(self) -> np.ndarray:
        """(N,) sample instants."""
        return self.t0 + self.dt * np.arange(self.values.shape[0])

    def __call__(self, t: float) -> np.ndarray:
        s = (t - self.t0) / self.dt
        if s <= 0.0:
            return self.values[0]
        i = int(s)
        if i >= self._last:
            return self.values[self._last]
        f = s - i
        return self.values[i] + f * (self._c1[i] + f * (self._c2[i] + f * self._c3[i]))

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Vectorised interpolation at times t (M,) -> (M, ...)."""
        s = np.clip((np.asarray(t, float) - self.t0) / self.dt, 0.0, float(self._last))
        i = np.minimum(s.astype(int), self._last - 1)
        f = (s - i).reshape((-1,) + (1,) * (self.values.ndim - 1))
        return self.values[i] + f * (self._c1[i] + f * (self._c2[i] + f * self._c3[i]))
