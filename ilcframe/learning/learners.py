"""ilcframe's own learning laws as registry entries (:mod:`ilcframe.learning.registry`): config, builder, LawSpec.

Each law is a pure function of time-first arrays (:mod:`ilcframe.learning.laws`,
:mod:`ilcframe.learning.norm_optimal`); one Learner, :class:`FeedforwardLearner`, applies a law ``u_k, e_k ->
u_{k+1}`` and then the optional zero-phase Q-filter to ``memory[plant.memory_key]`` (N, m). It keeps all its
state in the Memory mapping (persisted after every trial), so ``update`` is a pure function of (memory, record)
and a resumed campaign continues bit-identically.

``p_type`` (PTypeConfig)      u_{k+1} = Q[ u_k + kLP e_k(t+1) ]                                   u_1 = 0
``pd_type`` (PDTypeConfig)    u_{k+1} = Q[ u_k + kLP e_k(t+1) + kLD (e_k(t+1) - e_k(t)) ]         (SPEC eq. 7)
``norm_optimal`` (NormOptimalConfig), on the plant's lifted model G (beyond the papers):
                              u_{k+1} = Q[ u_k + (G^T Qe G + S)^-1 G^T Qe e_k ]     (Qe = qe I, S = s I)

Q is :class:`QFilterConfig` (shared by the three; ``cutoff_hz: null`` switches it off).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from ilcframe.errors import ConfigError
from ilcframe.experiment import Memory, check
from ilcframe.learning.laws import p_type, pd_type
from ilcframe.learning.norm_optimal import NormOptimalILC
from ilcframe.learning.qfilter import ZeroPhaseLowPass
from ilcframe.learning.registry import LawSpec, PlantModel
from ilcframe.signals import TrialRecord

Law = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (u_k (N, m), e_k (N, p)) -> u_{k+1} (N, m)


@dataclass(frozen=True)
class QFilterConfig:
    """Zero-phase Butterworth low-pass; ``cutoff_hz: null`` switches it off."""

    cutoff_hz: float | None = 5.0
    order: int = 2

    def __post_init__(self) -> None:
        check(self.cutoff_hz is None or self.cutoff_hz > 0, "q_filter.cutoff_hz",
              f"must be > 0 (or null for no filter), got {self.cutoff_hz}")
        check(1 <= self.order <= 8, "q_filter.order", f"must be 1..8, got {self.order}")


def check_norm_weights(qe: float, s: float) -> None:
    """The weights of the norm-optimal cost, qe ||e||^2 + s ||du||^2: both > 0 (s keeps the update well posed)."""
    check(qe > 0, "qe", f"must be > 0, got {qe}")
    check(s > 0, "s", f"must be > 0 (it keeps the update well posed), got {s}")


def check_law_name(name: str, law: str) -> None:
    check(name == law, "name", f"a {law} config must be named {law!r}, got {name!r}")


def _check_gain(value: float, key: str) -> None:
    check(value >= 0, key, f"learning gain must be >= 0, got {value}")


@dataclass(frozen=True)
class PTypeConfig:
    name: str = "p_type"
    kLP: float = 1.0  # proportional learning gain, feedforward unit / error unit
    q_filter: QFilterConfig = field(default_factory=QFilterConfig)

    def __post_init__(self) -> None:
        check_law_name(self.name, "p_type")
        _check_gain(self.kLP, "kLP")


@dataclass(frozen=True)
class PDTypeConfig:
    name: str = "pd_type"
    kLP: float = 1.0  # proportional learning gain, feedforward unit / error unit
    kLD: float = 1.5  # derivative (difference) learning gain, feedforward unit / error unit
    q_filter: QFilterConfig = field(default_factory=QFilterConfig)

    def __post_init__(self) -> None:
        check_law_name(self.name, "pd_type")
        _check_gain(self.kLP, "kLP")
        _check_gain(self.kLD, "kLD")


@dataclass(frozen=True)
class NormOptimalConfig:
    name: str = "norm_optimal"
    qe: float = 1.0  # weight on the predicted error, 1/(error unit)^2
    s: float = 1e-4  # weight on the change of the feedforward, 1/(feedforward unit)^2
    q_filter: QFilterConfig = field(default_factory=QFilterConfig)

    def __post_init__(self) -> None:
        check_law_name(self.name, "norm_optimal")
        check_norm_weights(self.qe, self.s)


def make_qfilter(cfg: QFilterConfig, sample_rate_hz: float,
                 key: str = "q_filter") -> Callable[[np.ndarray], np.ndarray] | None:
    """The Q-filter of ``cfg`` at ``sample_rate_hz`` (None when off); ConfigError naming ``<key>.cutoff_hz`` for a
    cutoff at or above Nyquist."""
    if cfg.cutoff_hz is None:
        return None
    nyquist = sample_rate_hz / 2
    if cfg.cutoff_hz >= nyquist:
        raise ConfigError(f"{key}.cutoff_hz", f"{cfg.cutoff_hz} Hz is at or above the Nyquist frequency {nyquist:g} Hz",
                          f"0 < cutoff_hz < {nyquist:g}")
    return ZeroPhaseLowPass(order=cfg.order, cutoff_hz=cfg.cutoff_hz, fs_hz=sample_rate_hz)


@dataclass(frozen=True)
class FeedforwardLearner:
    """Learns ``memory[key]`` (N, m) from ``record.signals[error_signal]`` (N, p): ``law`` then ``qfilter``."""

    law: Law
    shape: tuple[int, int]
    qfilter: Callable[[np.ndarray], np.ndarray] | None = None
    key: str = "feedforward"
    error_signal: str = "error"
    error_channels: int = 1  # p

    def initial(self) -> Memory:
        return {self.key: np.zeros(self.shape)}

    def update(self, memory: Memory, record: TrialRecord, k: int) -> Memory:
        u, e = memory[self.key], record.signals[self.error_signal].reshape(self.shape[0], self.error_channels)
        nxt = self.law(u, e)
        if self.qfilter is not None:
            nxt = self.qfilter(nxt)
        return {**memory, self.key: nxt}


def learner_of(law: Law, q_filter: QFilterConfig, plant: PlantModel) -> FeedforwardLearner:
    return FeedforwardLearner(law, plant.shape, make_qfilter(q_filter, 1.0 / plant.dt), plant.memory_key,
                              plant.error_signal, plant.outputs)


def build_p_type(cfg: PTypeConfig, plant: PlantModel) -> FeedforwardLearner:
    return learner_of(partial(p_type, kLP=cfg.kLP), cfg.q_filter, plant)


def build_pd_type(cfg: PDTypeConfig, plant: PlantModel) -> FeedforwardLearner:
    return learner_of(partial(pd_type, kLP=cfg.kLP, kLD=cfg.kLD), cfg.q_filter, plant)


def build_norm_optimal(cfg: NormOptimalConfig, plant: PlantModel) -> FeedforwardLearner:
    """The norm-optimal update with the plant's shift (u(t) reaching e(t + shift)), on its state-space
    realisation when it declares one (a banded solve per trial), else on ``plant.lifted_model()``; factored once."""
    realisation = plant.realisation()
    if realisation is not None:
        ilc = NormOptimalILC(None, cfg.qe, cfg.s, shift=plant.shift, state_space=realisation,
                             n_samples=plant.n_samples)
    elif plant.lifted is not None:
        ilc = NormOptimalILC(plant.lifted_model(), cfg.qe, cfg.s, shift=plant.shift)
    else:
        raise ConfigError("name", "norm_optimal works on the plant's lifted model or its realisation, and this "
                          "experiment declares only a linearisation", "norm_optimal_ltv")
    return learner_of(ilc.update, cfg.q_filter, plant)


P_TYPE = LawSpec("p_type", PTypeConfig, build_p_type, description="P-type ILC")
PD_TYPE = LawSpec("pd_type", PDTypeConfig, build_pd_type, description="PD-type ILC (SPEC eq. 7)")
NORM_OPTIMAL = LawSpec("norm_optimal", NormOptimalConfig, build_norm_optimal, needs_model=True,
                       description="norm-optimal ILC on a lifted model")
