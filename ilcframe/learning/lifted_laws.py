"""Model-based laws on the plant's lifted model G as registry entries (:mod:`ilcframe.learning.registry`).

Each applies a law of :mod:`ilcframe.learning.inverse_model` or :mod:`ilcframe.learning.steepest_descent` on G's
window (u(0 .. N-1-shift), e(shift .. N-1); :func:`~ilcframe.learning._lifted_io.on_window`), then the optional
zero-phase Q-filter, through :class:`~ilcframe.learning.learners.FeedforwardLearner` (all state in the memory).

``inverse_model`` (InverseModelConfig), the designed heuristic law (learning filter from an approximate inverse):
    u_{k+1} = Q[ u_k + gamma G^+ e_k ],   G^+ = (G^T G + lam I)^-1 G^T,   lam = regularisation * s_max(G)^2
    (regularisation = 0: the exact lifted inverse G^-1). On the model without Q, e_{k+1} = (1 - gamma) e_k up to
    the regularisation; a model whose gain is off by (1 + delta) stays monotone for gamma < 2 / (1 + delta).
``steepest_descent`` (SteepestDescentConfig):
    u_{k+1} = Q[ u_k + beta_k G^T e_k ],   beta_k = step_scale ||G^T e_k||^2 / ||G G^T e_k||^2
    (the exact line search of ||e||^2 on the model, monotone there for 0 < step_scale <= 1), or a fixed step
    beta (``fixed_step``), monotone on the model for beta < 2 / s_max(G)^2.
``constrained`` (ConstrainedConfig): the norm-optimal update with input and rate bounds, a QP
    (:mod:`ilcframe.learning.constrained`):
    u_{k+1} = argmin ||e_k - G (u - u_k)||^2_{qe I} + ||u - u_k||^2_{s I}
              s.t.  u_min <= u(t) <= u_max,   |u(t+1) - u(t)| <= rate_max dt
    on the plant's state-space realisation when it declares one (a sparse QP, O(N) per interior-point
    iteration), else on the dense lifted G. No Q-filter: a filtered input could leave the bounds. The last
    ``shift`` inputs, which reach no sample, hold the window's last value (within the bounds, at zero rate).

The regularisation is relative to s_max(G)^2 so that one value suits plants of any gain: lam = 1e-3 s_max^2
caps the inverse's gain at about 1 / (2 sqrt(lam)) = 16 / s_max, enough to keep the lifted inverse of a sampled
plant's zero near z = -1 (torque to angle under a zero-order hold) from amplifying noise at Nyquist.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial

import numpy as np
from scipy.sparse.linalg import svds

from ilcframe.errors import ConfigError
from ilcframe.experiment import check
from ilcframe.learning._lifted_io import on_window
from ilcframe.learning._validate import LearningInputError
from ilcframe.learning.constrained import ConstrainedILC
from ilcframe.learning.inverse_model import InverseModelILC
from ilcframe.learning.learners import FeedforwardLearner, QFilterConfig, check_law_name, check_norm_weights, learner_of
from ilcframe.learning.registry import LawSpec, PlantModel
from ilcframe.learning.steepest_descent import optimal_step


@dataclass(frozen=True)
class InverseModelConfig:
    name: str = "inverse_model"
    gamma: float = 0.5  # learning gain on the inverse, 0 < gamma < 2 (1: the model's error removed in one trial)
    regularisation: float = 1e-3  # lam / s_max(G)^2; 0: the exact inverse (refused when G is ill-conditioned)
    q_filter: QFilterConfig = field(default_factory=QFilterConfig)

    def __post_init__(self) -> None:
        check_law_name(self.name, "inverse_model")
        check(0 < self.gamma < 2, "gamma", f"must be in (0, 2) (monotone on the model), got {self.gamma}")
        check(self.regularisation >= 0, "regularisation", f"must be >= 0, got {self.regularisation}")


@dataclass(frozen=True)
class SteepestDescentConfig:
    name: str = "steepest_descent"
    step_scale: float = 1.0  # times the exact line-search step on the model, in (0, 1]
    fixed_step: float | None = None  # a fixed beta instead of the line search (null: line search)
    q_filter: QFilterConfig = field(default_factory=QFilterConfig)

    def __post_init__(self) -> None:
        check_law_name(self.name, "steepest_descent")
        check(0 < self.step_scale <= 1, "step_scale", f"must be in (0, 1], got {self.step_scale}")
        check(self.fixed_step is None or self.fixed_step > 0, "fixed_step",
              f"must be > 0 (or null for the line search), got {self.fixed_step}")


@dataclass(frozen=True)
class ConstrainedConfig:
    name: str = "constrained"
    qe: float = 1.0  # weight on the predicted error, 1/(error unit)^2
    s: float = 1e-4  # weight on the change of the feedforward, 1/(feedforward unit)^2
    u_min: float | None = None  # feedforward lower bound, feedforward unit (null: none)
    u_max: float | None = None  # feedforward upper bound (null: none)
    rate_max: float | None = None  # |du/dt| bound, feedforward unit / s (null: none)

    def __post_init__(self) -> None:
        check_law_name(self.name, "constrained")
        check_norm_weights(self.qe, self.s)
        check(self.u_min is None or self.u_max is None or self.u_min < self.u_max, "u_max",
              f"must be above u_min = {self.u_min}, got {self.u_max}")
        check(self.rate_max is None or self.rate_max > 0, "rate_max", f"must be > 0 (or null), got {self.rate_max}")


def top_singular_value(G: np.ndarray) -> float:
    """s_max(G) by a Lanczos iteration (ARPACK): an SVD of a 2000-square G would take seconds."""
    if min(G.shape) < 3:
        return float(np.linalg.norm(G, 2))
    return float(svds(G, k=1, return_singular_vectors=False, random_state=0)[0])


def lifted_of(plant: PlantModel, law: str) -> np.ndarray:
    """The plant's lifted G, or a ConfigError naming ``name`` when the experiment declares none."""
    G = plant.lifted_model()
    if G is None:
        raise ConfigError("name", f"{law} works on the plant's lifted model G, and this experiment declares only "
                          "a realisation or a linearisation", "norm_optimal, constrained, norm_optimal_ltv")
    if not np.any(G):
        raise ConfigError("name", f"the plant's lifted model is zero: its input reaches no output, so {law} has "
                          "nothing to learn with", "check the experiment's plant model")
    return G


def build_inverse_model(cfg: InverseModelConfig, plant: PlantModel) -> FeedforwardLearner:
    G = lifted_of(plant, "inverse_model")
    lam = cfg.regularisation * top_singular_value(G) ** 2
    try:
        ilc = InverseModelILC(G, cfg.gamma, lam)  # factorised once, from config
    except (LearningInputError, np.linalg.LinAlgError) as e:
        raise ConfigError("regularisation", f"{cfg.regularisation} leaves the lifted inverse unusable: {e}",
                          "a positive value, e.g. 1e-3 (relative to s_max(G)^2)") from None
    return learner_of(partial(on_window, ilc.update, shift=plant.shift), cfg.q_filter, plant)


def _steepest_descent_window(u: np.ndarray, e: np.ndarray, G: np.ndarray, cfg: SteepestDescentConfig) -> np.ndarray:
    m = u.shape[1]
    e_l = e.reshape(-1)
    beta = cfg.fixed_step if cfg.fixed_step is not None else cfg.step_scale * optimal_step(G, e_l)
    return (u.reshape(-1) + beta * (G.T @ e_l)).reshape(-1, m)


def build_steepest_descent(cfg: SteepestDescentConfig, plant: PlantModel) -> FeedforwardLearner:
    G = lifted_of(plant, "steepest_descent")
    law = partial(_steepest_descent_window, G=G, cfg=cfg)
    return learner_of(partial(on_window, law, shift=plant.shift), cfg.q_filter, plant)


def build_constrained(cfg: ConstrainedConfig, plant: PlantModel) -> FeedforwardLearner:
    """On ``plant.realisation()`` when declared (the sparse QP), else on ``plant.lifted_model()``."""
    bounds = {"lo": cfg.u_min, "hi": cfg.u_max, "rate": None if cfg.rate_max is None else cfg.rate_max * plant.dt}
    realisation = plant.realisation()
    if realisation is not None:
        ilc = ConstrainedILC(None, cfg.qe, cfg.s, state_space=realisation, shift=plant.shift,
                             n_samples=plant.n_samples - plant.shift, **bounds)
    else:
        ilc = ConstrainedILC(lifted_of(plant, "constrained"), cfg.qe, cfg.s, n_inputs=plant.n_inputs, **bounds)
    no_filter = QFilterConfig(cutoff_hz=None)
    return learner_of(partial(on_window, ilc.update, shift=plant.shift, tail="hold"), no_filter, plant)


INVERSE_MODEL = LawSpec("inverse_model", InverseModelConfig, build_inverse_model, needs_model=True,
                        description="inverse-model ILC (regularised lifted inverse, zero-phase Q)")
STEEPEST_DESCENT = LawSpec("steepest_descent", SteepestDescentConfig, build_steepest_descent, needs_model=True,
                           description="steepest-descent (lifted gradient) ILC with a line-search step")
CONSTRAINED = LawSpec("constrained", ConstrainedConfig, build_constrained, needs_model=True,
                      description="constrained norm-optimal ILC: input and rate bounds, a QP")
