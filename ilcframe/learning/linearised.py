"""Lifted models of time-varying plants, and norm-optimal ILC on a nonlinear plant linearised along the last trial.

Time-varying plant over one trial of N samples, from the same initial state x(0):

    x(t+1) = A_t x(t) + B_t u(t),    y(t) = C_t x(t) + D_t u(t),        t = 0 .. N-1

With the transition matrix Phi(t, s) = A_{t-1} A_{t-2} ... A_s (Phi(t, t) = I),

    y(t) = C_t Phi(t, 0) x(0) + sum_{j < t} C_t Phi(t, j+1) B_j u(j) + D_t u(t)

Lifted with the shift r (rows y(r .. N-1), columns u(0 .. N-1-r), blocks p x m, stacked time-first like
:mod:`ilcframe.learning.lifted`), block (i, j) is the response of y(i + r) to u(j):

    G[i, j] = C_{i+r} Phi(i+r, j+1) B_j   (i + r > j),    D_{i+r}   (i + r = j),    0   (i + r < j)

so G maps u(0 .. N-1-r) to y(r .. N-1), the window of :class:`~ilcframe.learning.registry.PlantModel`. The shift
r is valid only if y(t) does not depend on u(t-r+1 .. t) (D_t = 0 for r >= 1, also C_{t+1} B_t = 0 for r >= 2,
...): refused otherwise. A_0 (x(0) is the trial's fixed start), A_{N-1} and B_{N-1} (x(N) lies beyond the trial)
do not enter G. For constant matrices G is ``lifted_matrix(A, B, C, D, N - r, r)``.

A nonlinear plant x(t+1) = f_t(x(t), u(t)), y(t) = h_t(x(t), u(t)) has along a trial's trajectory (x_k, u_k) the
Jacobians A_t = df_t/dx, B_t = df_t/du, C_t = dh_t/dx, D_t = dh_t/du; to first order in du,
y(u_k + du) = y(u_k) + G_k du with G_k their lifted matrix. An experiment declares that map as
``PlantModel.linearised``: x -> G_k, x the record's signal ``PlantModel.trajectory_signal`` (N, .).

Law ``norm_optimal_ltv`` (:class:`LinearisedNormOptimalConfig`): the norm-optimal update (as
:mod:`ilcframe.learning.norm_optimal`, Qe = qe I, S = s I) on the model linearised along a recent trial,

    u_{k+1} = Q[ u_k + (G_j^T Qe G_j + S)^-1 G_j^T Qe e_k ],    G_j = plant.linearised(x_j)

with x_j the trajectory of the last trial the model was refreshed at: every ``refresh_every`` updates (updates
1, 1 + refresh_every, ...; x_j is then trial k's own trajectory). With refresh_every = 1 this is a damped
Gauss-Newton (Levenberg-Marquardt) step on ||e(u)||_Qe^2 with damping S. It removes the error a fixed model makes
along the path (the LTI law's rate is set by that model error); with fixed damping it still converges linearly,
each mode by s / (sigma_i^2 + s) per trial near the solution (Qe = I), approaching Newton's quadratic rate only as
s -> 0.

The memory holds the trajectory x_j (``norm_optimal_ltv_trajectory``, (N, p): the trajectory is taken to have
the error's width p, as the finger's measured angle does) and the count of updates made
(``norm_optimal_ltv_updates``, a 0-d int), so a resumed learner rebuilds the same G from the memory alone. The
learner caches the factorised update keyed on the stored trajectory's bytes; a fresh learner computes the same
factor, so results do not depend on the cache. A plant that declares no ``linearised`` is refused (ConfigError
naming ``name``) rather than given the LTI model: that law is ``norm_optimal``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ilcframe.errors import ConfigError
from ilcframe.experiment import Memory, check
from ilcframe.learning._validate import LearningInputError, check_array_finite
from ilcframe.learning.learners import QFilterConfig, check_law_name, check_norm_weights, make_qfilter
from ilcframe.learning.norm_optimal import NormOptimalILC
from ilcframe.learning.registry import LawSpec, PlantModel
from ilcframe.signals import TrialRecord

PREFIX = "norm_optimal_ltv_"


def _per_sample(M: object, n_samples: int | None, name: str) -> np.ndarray:
    """``M`` as (N, a, b): a 2-D matrix is the same at every sample, a 3-D array gives one per sample."""
    arr = np.asarray(M, dtype=float)
    if arr.ndim == 2 and n_samples is not None:
        arr = np.broadcast_to(arr, (n_samples, *arr.shape))
    if arr.ndim != 3:
        raise LearningInputError(f"{name} must be (N, rows, cols), one matrix per sample, or one 2-D matrix for "
                                 f"every sample, got shape {np.shape(M)}")
    if n_samples is not None and arr.shape[0] != n_samples:
        raise LearningInputError(f"{name} has {arr.shape[0]} samples, the other matrices {n_samples}")
    check_array_finite(arr.reshape(arr.shape[0], -1), name)
    return arr


def _sequences(As, Bs, Cs, Ds, n_samples):
    """The four sequences as (N, ., .) arrays with consistent dimensions; Ds None: zero."""
    for M in (As, Bs, Cs, Ds):
        if n_samples is None and M is not None and np.ndim(M) == 3:
            n_samples = np.shape(M)[0]
    if n_samples is None:
        raise LearningInputError("lifted_ltv needs n_samples when every matrix is given as one constant matrix")
    A, B, C = (_per_sample(M, n_samples, name) for M, name in ((As, "As"), (Bs, "Bs"), (Cs, "Cs")))
    n, m, p = A.shape[1], B.shape[2], C.shape[1]
    D = np.zeros((n_samples, p, m)) if Ds is None else _per_sample(Ds, n_samples, "Ds")
    for arr, want, name in ((A, (n, n), "As"), (B, (n, m), "Bs"), (C, (p, n), "Cs"), (D, (p, m), "Ds")):
        if arr.shape[1:] != want:
            raise LearningInputError(f"{name} holds {arr.shape[1:]} matrices, but the state has {n} entries, "
                                     f"Bs {m} inputs and Cs {p} outputs: {name} must be {want}")
    return A, B, C, D


def lifted_ltv(As, Bs, Cs, Ds, shift: int = 0, n_samples: int | None = None) -> np.ndarray:
    """Lifted G ((N - shift) p, (N - shift) m) of the time-varying plant (A_t, B_t, C_t, D_t), t = 0 .. N-1:
    u(0 .. N-1-shift) -> y(shift .. N-1) (module docstring). Each argument is (N, rows, cols) or one 2-D matrix for
    every sample (then ``n_samples`` gives N if none is per-sample); Ds may be None (zero)."""
    A, B, C, D = _sequences(As, Bs, Cs, Ds, n_samples)
    N, p, m = A.shape[0], C.shape[1], B.shape[2]
    r = int(shift)
    if not 0 <= r < N:
        raise LearningInputError(f"shift must be in 0 .. N-1 = {N - 1}, got {shift}")
    full = np.zeros((N, p, N, m))  # y(t) against u(j), every t and j
    X = np.zeros((A.shape[1], N, m))  # column block j: Phi(t, j+1) B_j for j < t, zero for j >= t
    for t in range(N):
        full[t] = np.einsum("pn,njm->pjm", C[t], X)
        full[t, :, t] = D[t]
        X = np.einsum("ab,bjm->ajm", A[t], X)
        X[:, t] = B[t]
    _check_shift(full, r)
    return full[r:, :, :N - r].reshape((N - r) * p, (N - r) * m)


def _check_shift(full: np.ndarray, r: int) -> None:
    """Refuse a shift r for which y(t) responds to one of u(t-r+1 .. t) (it would lie outside the window)."""
    scale = max(float(np.abs(full).max()), 1e-300)
    for d in range(r):  # d = t - j: the response of y(t) to u(t - d)
        t = np.arange(d, full.shape[0])
        worst = float(np.abs(full[t, :, t - d]).max()) if t.size else 0.0
        if worst > 1e-12 * scale:
            raise LearningInputError(f"shift = {r}, but y(t) responds to u(t - {d}) (largest such block "
                                     f"{worst:.3g}): the plant's relative degree is {d}; use shift <= {d}")


@dataclass(frozen=True)
class LinearisedNormOptimalConfig:
    name: str = "norm_optimal_ltv"
    qe: float = 1.0  # weight on the predicted error, 1/(error unit)^2
    s: float = 1e-4  # weight on the change of the feedforward, 1/(feedforward unit)^2
    refresh_every: int = 1  # updates between re-linearisations (1: along every trial)
    q_filter: QFilterConfig = field(default_factory=QFilterConfig)

    def __post_init__(self) -> None:
        check_law_name(self.name, "norm_optimal_ltv")
        check_norm_weights(self.qe, self.s)
        check(self.refresh_every >= 1, "refresh_every", f"must be >= 1 (updates between linearisations), got "
              f"{self.refresh_every}")


class LinearisedNormOptimalLearner:
    """Norm-optimal ILC on ``plant.linearised`` along the stored trajectory (module docstring)."""

    def __init__(self, plant: PlantModel, qe: float, s: float, refresh_every: int,
                 qfilter: Callable[[np.ndarray], np.ndarray] | None = None):
        if plant.linearised is None:
            raise ValueError("the plant declares no linearisation")
        self.plant, self.qe, self.s, self.refresh_every, self.qfilter = plant, qe, s, refresh_every, qfilter
        self.trajectory_shape = (plant.n_samples, plant.outputs)
        self._cache: dict[bytes, NormOptimalILC] = {}  # the last trajectory's factorised update

    def initial(self) -> Memory:
        return {self.plant.memory_key: np.zeros(self.plant.shape),
                PREFIX + "trajectory": np.zeros(self.trajectory_shape),
                PREFIX + "updates": np.asarray(0, dtype=np.int64)}

    def update(self, memory: Memory, record: TrialRecord, k: int) -> Memory:
        plant = self.plant
        count = int(memory[PREFIX + "updates"])
        x = self.trajectory(record) if count % self.refresh_every == 0 else memory[PREFIX + "trajectory"]
        u = memory[plant.memory_key]
        e = np.asarray(record.signals[plant.error_signal], dtype=float).reshape(plant.n_samples, plant.outputs)
        nxt = self.law(x).update(u, e)
        if self.qfilter is not None:
            nxt = self.qfilter(nxt)
        return {**memory, plant.memory_key: np.ascontiguousarray(nxt), PREFIX + "trajectory": x,
                PREFIX + "updates": np.asarray(count + 1, dtype=np.int64)}

    def trajectory(self, record: TrialRecord) -> np.ndarray:
        """The record's trajectory signal as a C-ordered float (N, p) array."""
        name = self.plant.trajectory_signal
        if name not in record.signals:
            raise LearningInputError(f"norm_optimal_ltv linearises along the record's signal {name!r}, which this "
                                     f"record lacks (it has: {', '.join(record.signals)})")
        x = np.asarray(record.signals[name], dtype=float)
        x = x[:, None] if x.ndim == 1 else x
        if x.shape != self.trajectory_shape:
            raise LearningInputError(f"the trajectory signal {name!r} is {x.shape}; norm_optimal_ltv keeps it in "
                                     f"its memory as {self.trajectory_shape} (N, p)")
        check_array_finite(x, name)
        return np.ascontiguousarray(x)

    def model(self, x: np.ndarray) -> np.ndarray:
        """G linearised along x, checked against N, m, p and the shift."""
        plant = self.plant
        G = np.asarray(plant.linearised(x), dtype=float)
        n = plant.n_samples - plant.shift
        want = (n * plant.outputs, n * plant.n_inputs)
        if G.shape != want:
            raise LearningInputError(f"the plant's linearised model is {G.shape}, but N = {plant.n_samples}, m = "
                                     f"{plant.n_inputs}, p = {plant.outputs}, shift = {plant.shift} need {want}")
        check_array_finite(G, "the linearised model G")
        return G

    def law(self, x: np.ndarray) -> NormOptimalILC:
        """The norm-optimal update on G(x), factorised once per trajectory."""
        key = np.ascontiguousarray(x, dtype=float).tobytes()
        if key not in self._cache:
            self._cache = {key: NormOptimalILC(self.model(x), self.qe, self.s, shift=self.plant.shift)}
        return self._cache[key]


def build_norm_optimal_ltv(cfg: LinearisedNormOptimalConfig, plant: PlantModel) -> LinearisedNormOptimalLearner:
    """The linearised norm-optimal learner; ConfigError naming ``name`` for a plant without ``linearised``."""
    if plant.linearised is None:
        raise ConfigError("name", "norm_optimal_ltv linearises the plant along each trial's trajectory, and this "
                          "experiment declares no linearisation (PlantModel.linearised)",
                          "norm_optimal for the plant's LTI model, or a plant that declares linearised")
    return LinearisedNormOptimalLearner(plant, cfg.qe, cfg.s, cfg.refresh_every,
                                        make_qfilter(cfg.q_filter, 1.0 / plant.dt))


NORM_OPTIMAL_LTV = LawSpec("norm_optimal_ltv", LinearisedNormOptimalConfig, build_norm_optimal_ltv, needs_model=True,
                           description="norm-optimal ILC on the plant linearised along the last trial")
