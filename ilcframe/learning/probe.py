"""Probing a learner through its own contract: the lifted operators of a linear update, and whether it is linear.

A learner (``learner.update(memory, record, k)``, :mod:`ilcframe.experiment`) whose update of the learned entry
u = memory[plant.memory_key] (N, m) from the record's e = signals[plant.error_signal] (N, p) is linear,

    u_{k+1} = Q u_k + (Q L) e_k                                   (lifted: Q (N m, N m), Q L (N m, N p)),

answers the unit impulse u = e_j, e = 0 with column j of Q, and u = 0, e = e_j with column j of Q L (a synthetic
TrialRecord carrying only ``plant.error_signal``; every other memory entry keeps its ``initial()`` value); its
answers to impulses at mid-record are the taps of its (non-causal) filters there. Linearity is verified, not
assumed: superposition and homogeneity on seeded random inputs at scales 1e-3, 1 and 1e3, a zero answer to zero
inputs, the same answer at other trial indices k, the same answer from the memory one update later (no state
beyond u_k), and agreement with the probed matrices. A law that fails any of them is refused naming the law.
Used by :mod:`ilcframe.learning.check`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ilcframe.errors import ConfigError, IlcError
from ilcframe.experiment import Learner, Memory
from ilcframe.learning.registry import PlantModel
from ilcframe.signals import TrialRecord

__all__ = ["LINEARITY_RTOL", "LearnerOperators", "estimate_probe_seconds", "probe_learner"]

#: relative defect above which the learner's update is taken as not linear
LINEARITY_RTOL = 1e-6
#: scales of the random inputs of the linearity checks (a bound or a dead zone shows at one of them)
LINEARITY_SCALES = (1e-3, 1.0, 1e3)


@dataclass(frozen=True)
class LearnerOperators:
    """The learner's linear update as probed: mid-record taps (always) and lifted matrices (``lifted=True``).

    q_taps (N, m, m), ql_taps (N, m, p): answer at sample t to the impulse at n0, lag t - n0;
    Q (N m, N m), QL (N m, N p): lifted, time-first (None without the lifted probes)."""

    n0: int
    q_taps: np.ndarray
    ql_taps: np.ndarray
    Q: np.ndarray | None
    QL: np.ndarray | None
    linearity_defect: float
    calls: int
    seconds: float


class _Prober:
    """Calls ``learner.update`` on (u, e) with a synthetic record; every other memory entry as ``initial()``."""

    def __init__(self, learner: Learner, plant: PlantModel, law: str):
        self.learner, self.plant, self.law = learner, plant, law
        self.N, self.m, self.p = plant.n_samples, plant.n_inputs, plant.outputs
        self.key = plant.memory_key
        self.t = np.arange(self.N) * plant.dt
        self.calls = 0
        try:
            memory = learner.initial()
        except Exception as e:  # a learner's own bug: name it, keep the message
            raise self._failure("initial()", e) from None
        if not isinstance(memory, Mapping) or self.key not in memory:
            raise ConfigError("learner.name", f"learner {law!r} keeps no memory entry {self.key!r} (the plant "
                              "model's memory_key): the check probes that entry")
        if np.shape(memory[self.key]) != (self.N, self.m):
            raise ConfigError("learner.name", f"learner {law!r}'s memory entry {self.key!r} is "
                              f"{np.shape(memory[self.key])}, the plant model says {(self.N, self.m)}")
        self.extras = {k: _read_only(v) for k, v in memory.items() if k != self.key}

    def _failure(self, what: str, e: Exception) -> ConfigError:
        return ConfigError("learner.name", f"learner {self.law!r} failed in {what} on the check's synthetic input "
                           f"(a record with only {self.plant.error_signal!r}, the memory entry {self.key!r}): "
                           f"{type(e).__name__}: {e}")

    def __call__(self, u: np.ndarray, e: np.ndarray, k: int = 1, extras: Memory | None = None,
                 full: bool = False) -> Any:
        memory = {**(self.extras if extras is None else extras), self.key: _read_only(u.reshape(self.N, self.m))}
        record = TrialRecord(t=self.t, signals={self.plant.error_signal: e.reshape(self.N, self.p)}, metrics={})
        self.calls += 1
        try:
            out = self.learner.update(memory, record, k)
            nxt = np.asarray(out[self.key], dtype=float)
        except IlcError:
            raise
        except Exception as exc:
            raise self._failure("update()", exc) from None
        if nxt.shape != (self.N, self.m):
            raise ConfigError("learner.name", f"learner {self.law!r} returned {self.key!r} of shape {nxt.shape}, "
                              f"not {(self.N, self.m)}")
        return (nxt, out) if full else nxt

    def impulse(self, j: int, of_error: bool) -> np.ndarray:
        """The flattened answer (N m,) to the unit impulse at flat index j of e (of_error) or of u."""
        u, e = np.zeros(self.N * self.m), np.zeros(self.N * self.p)
        (e if of_error else u)[j] = 1.0
        return self(u, e).reshape(-1)


def _read_only(x: Any) -> Any:
    arr = np.array(x, copy=True)
    arr.flags.writeable = False
    return arr


def _refuse(law: str, why: str) -> ConfigError:
    return ConfigError("learner.name", f"learner {law!r} is not linear in (u_k, e_k): {why}. The check covers laws "
                       "whose update is one fixed linear map u_{k+1} = Q u_k + Q L e_k, not bounded or constrained "
                       "updates, line searches, dead zones or laws over several past trials")


def _rel(a: np.ndarray, b: np.ndarray, scale: float) -> float:
    return float(np.linalg.norm(a - b)) / max(scale, 1e-300)


def _check_linear(probe: _Prober, Q: np.ndarray | None, QL: np.ndarray | None) -> float:
    """The largest relative defect of the linearity checks (module docstring); ConfigError above LINEARITY_RTOL."""
    rng = np.random.default_rng(20240611)
    N, m, p, law = probe.N, probe.m, probe.p, probe.law
    worst = 0.0

    def need(defect: float, why: str) -> None:
        nonlocal worst
        worst = max(worst, defect)
        if not defect <= LINEARITY_RTOL:
            raise _refuse(law, f"{why} (relative defect {defect:.2g})")

    zero = probe(np.zeros(N * m), np.zeros(N * p))
    for scale in LINEARITY_SCALES:
        u1, u2 = scale * rng.standard_normal(N * m), scale * rng.standard_normal(N * m)
        e1, e2 = scale * rng.standard_normal(N * p), scale * rng.standard_normal(N * p)
        a, b = rng.uniform(0.5, 2.0), -rng.uniform(0.5, 2.0)
        y1, y2 = probe(u1, e1), probe(u2, e2)
        n1, n2 = float(np.linalg.norm(y1)), float(np.linalg.norm(y2))
        if n1 == 0.0 or n2 == 0.0:
            raise _refuse(law, f"its update returns zero for random inputs of scale {scale:g}")
        need(_rel(probe(a * u1 + b * u2, a * e1 + b * e2), a * y1 + b * y2, abs(a) * n1 + abs(b) * n2),
             f"superposition fails at input scale {scale:g}")
        need(_rel(probe(3.0 * u1, 3.0 * e1), 3.0 * y1, 3.0 * n1), f"homogeneity fails at input scale {scale:g}")
        need(float(np.linalg.norm(zero)) / n1, f"it answers zero inputs with {float(np.linalg.norm(zero)):.3g} "
             "(an affine, not linear, update)")
        if Q is not None and QL is not None:
            need(_rel(y1.reshape(-1), Q @ u1 + QL @ e1, n1),
                 f"its answer to random inputs of scale {scale:g} is not the sum of its impulse answers")
        if scale != 1.0:
            continue
        for k in (2, 9):
            need(_rel(probe(u1, e1, k=k), y1, n1), f"its update changes with the trial index (k = {k} vs k = 1)")
        _, later = probe(u1, e1, full=True)  # the memory one update later: its other entries as a campaign has them
        extras = {key: _read_only(v) for key, v in later.items() if key != probe.key}
        if extras:
            need(_rel(probe(u2, e2, extras=extras), y2, n2),
                 "its update reads memory beyond the learned entry that changes over trials "
                 f"({', '.join(sorted(extras))}): a law over several past trials")
    return worst


def probe_learner(learner: Learner, plant: PlantModel, law: str = "learner", lifted: bool = True) -> LearnerOperators:
    """The learner's Q and Q L: mid-record taps, and the lifted matrices if ``lifted``; linearity verified."""
    start = time.perf_counter()
    probe = _Prober(learner, plant, law)
    N, m, p = probe.N, probe.m, probe.p
    if N < 4:
        raise ConfigError("learner.name", f"the check needs a trial of at least 4 samples, the plant model has {N}")
    n0 = N // 2
    Q = QL = None
    if lifted:
        Q = np.empty((N * m, N * m))
        QL = np.empty((N * m, N * p))
        for j in range(N * m):
            Q[:, j] = probe.impulse(j, of_error=False)
        for j in range(N * p):
            QL[:, j] = probe.impulse(j, of_error=True)
        q_taps = Q[:, n0 * m:(n0 + 1) * m].reshape(N, m, m)
        ql_taps = QL[:, n0 * p:(n0 + 1) * p].reshape(N, m, p)
    else:
        q_taps = np.stack([probe.impulse(n0 * m + i, of_error=False).reshape(N, m) for i in range(m)], axis=-1)
        ql_taps = np.stack([probe.impulse(n0 * p + j, of_error=True).reshape(N, m) for j in range(p)], axis=-1)
    defect = _check_linear(probe, Q, QL)
    return LearnerOperators(n0, q_taps, ql_taps, Q, QL, defect, probe.calls, time.perf_counter() - start)


def estimate_probe_seconds(learner: Learner, plant: PlantModel, law: str = "learner") -> float:
    """About how long the lifted probes (N (m + p) updates) take, from the time of three updates."""
    probe = _Prober(learner, plant, law)
    u, e = np.zeros(probe.N * probe.m), np.zeros(probe.N * probe.p)
    start = time.perf_counter()
    for _ in range(3):
        probe(u, e)
    return (time.perf_counter() - start) / 3 * probe.N * (probe.m + probe.p)


# ---------------------------------------------------------------------------------------------- frequency domain
