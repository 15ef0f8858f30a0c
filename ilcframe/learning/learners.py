"""Learner objects: the ILC laws of ``ilcframe.learning`` wrapped as the trial manager's Learner contract.

A learner keeps all its state in the Memory mapping (persisted after every trial), so ``update`` is a pure
function of (memory, record) and a resumed campaign continues bit-identically.

PD-type (SPEC eq. 7) with an optional zero-phase Q-filter applied to the whole updated signal:

    u_{k+1} = Q[ u_k + kLP e_k(t+1) + kLD (e_k(t+1) - e_k(t)) ],    u_1 = 0

P-type is the same with kLD = 0 (and its own law function, kept separate for clarity).

Norm-optimal (beyond the papers) on a lifted model G of the loop (e.g. ``finger_model.lifted_closed_loop``):

    u_{k+1} = u_k + (G^T Qe G + S)^-1 G^T Qe e_k         (Qe = qe I, S = s I), then the optional Q-filter
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ilcframe.errors import ConfigError
from ilcframe.experiment import Memory, check
from ilcframe.learning.laws import p_type, pd_type
from ilcframe.learning.norm_optimal import NormOptimalILC
from ilcframe.learning.qfilter import ZeroPhaseLowPass
from ilcframe.signals import TrialRecord


@dataclass(frozen=True)
class QFilterConfig:
    """Zero-phase Butterworth low-pass; ``cutoff_hz: null`` switches it off."""

    cutoff_hz: float | None = 5.0
    order: int = 2

    def __post_init__(self) -> None:
        check(self.cutoff_hz is None or self.cutoff_hz > 0, "q_filter.cutoff_hz",
              f"must be > 0 (or null for no filter), got {self.cutoff_hz}")
        check(1 <= self.order <= 8, "q_filter.order", f"must be 1..8, got {self.order}")


LEARNER_NAMES = ("pd_type", "p_type", "norm_optimal")


@dataclass(frozen=True)
class NormOptimalWeights:
    qe: float = 1.0  # weight on the predicted error, 1/rad^2
    s: float = 1e-4  # weight on the change of the feedforward, 1/(N m)^2

    def __post_init__(self) -> None:
        check(self.qe > 0, "norm_optimal.qe", f"must be > 0, got {self.qe}")
        check(self.s > 0, "norm_optimal.s", f"must be > 0 (it keeps the update well posed), got {self.s}")


@dataclass(frozen=True)
class PDLearnerConfig:
    name: str = "pd_type"
    kLP: float = 1.0
    kLD: float = 1.5
    q_filter: QFilterConfig = field(default_factory=QFilterConfig)
    norm_optimal: NormOptimalWeights = field(default_factory=NormOptimalWeights)

    def __post_init__(self) -> None:
        check(self.name in LEARNER_NAMES, "name", f"unknown learner {self.name!r}", ", ".join(LEARNER_NAMES))
        check(self.kLP >= 0, "kLP", f"learning gain must be >= 0, got {self.kLP}")
        check(self.kLD >= 0, "kLD", f"learning gain must be >= 0, got {self.kLD}")


def make_qfilter(cfg: QFilterConfig, sample_rate_hz: float, key: str) -> Callable[[np.ndarray], np.ndarray] | None:
    if cfg.cutoff_hz is None:
        return None
    nyquist = sample_rate_hz / 2
    if cfg.cutoff_hz >= nyquist:
        raise ConfigError(f"{key}.q_filter.cutoff_hz",
                          f"{cfg.cutoff_hz} Hz is at or above the Nyquist frequency {nyquist:g} Hz",
                          f"0 < cutoff_hz < {nyquist:g}")
    return ZeroPhaseLowPass(order=cfg.order, cutoff_hz=cfg.cutoff_hz, fs_hz=sample_rate_hz)


@dataclass
class PDTypeLearner:
    """Learns ``memory[key]`` (N, m) from ``record.signals[error_signal]`` (N, m) by the P- or PD-type law."""

    cfg: PDLearnerConfig
    shape: tuple[int, ...]
    qfilter: Callable[[np.ndarray], np.ndarray] | None = None
    key: str = "feedforward"
    error_signal: str = "error"

    def initial(self) -> Memory:
        return {self.key: np.zeros(self.shape)}

    def update(self, memory: Memory, record: TrialRecord, k: int) -> Memory:
        u, e = memory[self.key], record.signals[self.error_signal].reshape(self.shape)
        nxt = self._law(u, e)
        if self.qfilter is not None:
            nxt = self.qfilter(nxt)
        return {**memory, self.key: nxt}

    def _law(self, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        if self.cfg.name == "p_type":
            return p_type(u, e, self.cfg.kLP)
        return pd_type(u, e, self.cfg.kLP, self.cfg.kLD)


@dataclass
class NormOptimalLearner(PDTypeLearner):
    """Norm-optimal ILC with the model's lifted matrix G (N-1, N-1) (shift 1: u(t) acts on e(t+1))."""

    G: np.ndarray | None = None

    def __post_init__(self) -> None:
        w = self.cfg.norm_optimal
        self._ilc = NormOptimalILC(self.G, w.qe, w.s, shift=1)

    def _law(self, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        return self._ilc.update(u, e)
