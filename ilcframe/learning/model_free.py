"""Model-free gradient ILC: the plant's adjoint measured by extra trials on the plant itself.

Plant and window as in :mod:`ilcframe.learning.steepest_descent`: a SISO plant whose input u(t) first reaches the
error at e(t + s) (``plant.shift`` s), lifted on the window of n = N - s samples, u = u(0..n-1), e = e(s..N-1):

    e(u) = r - G u - (free response),    E(u) = 1/2 ||e(u)||^2,    dE/du = -G^T e

Steepest descent with the exact line search is u_{k+1} = u_k + beta_k G^T e_k, beta_k = ||g||^2 / ||G g||^2,
g = G^T e_k. Without a model, G^T is obtained by time reversal: with J the exchange matrix ((J v)(t) = v(n-1-t),
``rev``), the lifted matrix of an LTI plant is lower-triangular Toeplitz, so J G J = G^T and

    G^T e_k = J G (J e_k)

is one product with G, which one trial on the plant measures. One iteration is three trials (rollouts):

    1 nominal          apply u_k                    measure e_k
    2 adjoint probe    apply u_k + eps1 J e_k       measure e_p = e_k - eps1 G J e_k
                       g    = J (e_k - e_p) / eps1                    ( = G^T e_k )
    3 step probe       apply u_k + eps2 g           measure e_s = e_k - eps2 G g
                       G g  = (e_k - e_s) / eps2
                       beta = step_scale ||g||^2 / ||G g||^2          ( 0 when G g = 0 )
    then               u_{k+1} = Q[ u_k + beta g ]  and the next trial is nominal again

The reference, the free response and every repeating disturbance cancel in the differences e_k - e_p, e_k - e_s;
the plant must only be linear around u_k and repeat from trial to trial. The last s inputs reach no recorded error:
every trial's feedforward continues the window's last change there (as :func:`~ilcframe.learning._lifted_io.on_window`
does for the model-based laws).

Probe sizes. Each probe perturbs the input by the RMS amplitude

    a = probe_scale * max(rms(u_k), probe_floor)        eps1 = a / rms(e_k),    eps2 = a / rms(g)

(RMS over the window; eps = 0 when the signal it scales is zero, and then g = 0 or beta = 0: no change). A
measurement noise v on the error enters g as J (v_k - v_p) / eps1 and G g as (v_k - v_s) / eps2, so the relative
error of each estimate is about rms(v) / rms(probe response), the probe response being G times a perturbation of
RMS a: the probe must be large against the noise. It must also stay small against the operating point, or the
response of a nonlinear plant is no longer G times the perturbation; a fixed fraction ``probe_scale`` of the input
the plant already runs does both while the feedforward grows, and ``probe_floor`` (feedforward unit, RMS) sets the
probe while u_k is still small (u_1 = 0): choose it a few times above the input that makes an error of the noise's
size. On an exactly linear plant the estimates do not depend on eps (up to rounding).

Limits. J G J = G^T only for a SISO (or a MIMO plant with symmetric Markov parameters) time-invariant plant:
``build_model_free`` refuses m != 1 or p != 1. On a time-varying plant the probe measures J G J e_k, the gradient
of the time-reversed plant, not of this one. A campaign's trials are rollouts: one iteration takes three trials, and
the probe trials' errors (the nominal error plus the probe's response) appear in the campaign's metrics.

Memory (all state; ``update`` is a pure function of (memory, record)): ``plant.memory_key`` (N, m), the input the
next trial applies; ``model_free_phase`` (0-d int: the next trial's kind, 0 nominal, 1 adjoint probe, 2 step
probe); ``model_free_u`` (N, m) and ``model_free_e`` (N, p), the nominal trial's input and error;
``model_free_g`` (n, m), the measured gradient g; ``model_free_eps`` (0-d), the scale of the probe being applied;
``model_free_step`` (0-d), the last step beta.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ilcframe.errors import ConfigError
from ilcframe.experiment import Memory, check
from ilcframe.learning.learners import QFilterConfig, check_law_name, make_qfilter
from ilcframe.learning.registry import LawSpec, PlantModel
from ilcframe.signals import TrialRecord

NOMINAL, ADJOINT_PROBE, STEP_PROBE = 0, 1, 2
PREFIX = "model_free_"


@dataclass(frozen=True)
class ModelFreeConfig:
    name: str = "model_free"
    probe_scale: float = 0.1  # each probe's RMS input perturbation / max(rms(u_k), probe_floor), in (0, 1]
    probe_floor: float = 0.01  # feedforward unit (RMS): the probe's reference size while u_k is smaller
    step_scale: float = 1.0  # times the measured line-search step, in (0, 1]
    q_filter: QFilterConfig = field(default_factory=QFilterConfig)

    def __post_init__(self) -> None:
        check_law_name(self.name, "model_free")
        check(0 < self.probe_scale <= 1, "probe_scale", f"must be in (0, 1], got {self.probe_scale}")
        check(self.probe_floor > 0, "probe_floor", f"must be > 0 (the probe while u_k = 0), got {self.probe_floor}")
        check(0 < self.step_scale <= 1, "step_scale", f"must be in (0, 1], got {self.step_scale}")


def is_probe(memory: Memory) -> bool:
    """Whether the next trial of this memory is a probe (its error is not the learned input's); False for a memory
    of any other law."""
    return int(memory.get(PREFIX + "phase", NOMINAL)) != NOMINAL


def _phase(value: int) -> np.ndarray:
    return np.asarray(value, dtype=np.int64)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else 0.0


def probe_eps(amplitude: float, direction: np.ndarray) -> float:
    """The scale eps giving the perturbation eps * direction the RMS ``amplitude`` (0 for a zero direction)."""
    size = rms(direction)
    return amplitude / size if size > 0 else 0.0


def line_search_step(g: np.ndarray, Gg: np.ndarray) -> float:
    """||g||^2 / ||G g||^2, the exact minimiser of ||e_k - beta G g||^2 over beta when g = G^T e_k; 0 for G g = 0."""
    den = float(np.sum(Gg * Gg))
    return float(np.sum(g * g)) / den if den > 0 else 0.0


@dataclass(frozen=True)
class ModelFreeLearner:
    """The three-trial model-free gradient iteration of the module docstring on a SISO plant."""

    shape: tuple[int, int]  # (N, m)
    shift: int
    probe_scale: float
    probe_floor: float
    step_scale: float
    qfilter: Callable[[np.ndarray], np.ndarray] | None = None
    key: str = "feedforward"
    error_signal: str = "error"

    @property
    def window(self) -> int:
        return self.shape[0] - self.shift

    def initial(self) -> Memory:
        n, m = self.shape
        return {self.key: np.zeros(self.shape), PREFIX + "phase": _phase(NOMINAL),
                PREFIX + "u": np.zeros(self.shape), PREFIX + "e": np.zeros((n, 1)),
                PREFIX + "g": np.zeros((self.window, m)), PREFIX + "eps": np.asarray(0.0),
                PREFIX + "step": np.asarray(0.0)}

    def update(self, memory: Memory, record: TrialRecord, k: int) -> Memory:
        e = np.asarray(record.signals[self.error_signal], dtype=float).reshape(self.shape[0], 1)
        phase = int(memory[PREFIX + "phase"])
        if phase == NOMINAL:
            return self._after_nominal(memory, e)
        if phase == ADJOINT_PROBE:
            return self._after_adjoint_probe(memory, e)
        if phase == STEP_PROBE:
            return self._after_step_probe(memory, e)
        raise ValueError(f"memory[{PREFIX + 'phase'!r}] = {phase}, not one of 0 (nominal), 1, 2 (probes)")

    def amplitude(self, u: np.ndarray) -> float:
        """The RMS size a of each probe's input perturbation around the nominal input u (N, m)."""
        return self.probe_scale * max(rms(u[:self.window]), self.probe_floor)

    def applied(self, u: np.ndarray, du: np.ndarray) -> np.ndarray:
        """u (N, m) plus the window change du (n, m), its last sample continued over the last ``shift`` inputs."""
        nxt = np.array(u, dtype=float)
        nxt[:self.window] += du
        nxt[self.window:] += du[-1]
        return nxt

    def _after_nominal(self, memory: Memory, e: np.ndarray) -> Memory:
        u = np.asarray(memory[self.key], dtype=float)
        rev_e = e[self.shift:][::-1]
        eps1 = probe_eps(self.amplitude(u), rev_e)
        return {**memory, self.key: self.applied(u, eps1 * rev_e), PREFIX + "phase": _phase(ADJOINT_PROBE),
                PREFIX + "u": u.copy(), PREFIX + "e": e.copy(), PREFIX + "eps": np.asarray(eps1)}

    def _after_adjoint_probe(self, memory: Memory, e_p: np.ndarray) -> Memory:
        u, e, eps1 = memory[PREFIX + "u"], memory[PREFIX + "e"], float(memory[PREFIX + "eps"])
        s = self.shift
        g = ((e[s:] - e_p[s:]) / eps1)[::-1] if eps1 > 0 else np.zeros((self.window, self.shape[1]))
        eps2 = probe_eps(self.amplitude(u), g)
        return {**memory, self.key: self.applied(u, eps2 * g), PREFIX + "phase": _phase(STEP_PROBE),
                PREFIX + "g": np.ascontiguousarray(g), PREFIX + "eps": np.asarray(eps2)}

    def _after_step_probe(self, memory: Memory, e_s: np.ndarray) -> Memory:
        u, e, g, eps2 = (memory[PREFIX + n] for n in ("u", "e", "g", "eps"))
        s, eps2 = self.shift, float(eps2)
        Gg = (e[s:] - e_s[s:]) / eps2 if eps2 > 0 else np.zeros_like(g)
        beta = self.step_scale * line_search_step(g, Gg)
        nxt = self.applied(np.asarray(u, dtype=float), beta * g)
        if self.qfilter is not None:  # C-ordered, as a saved and loaded memory is (the filter may give a view)
            nxt = np.ascontiguousarray(self.qfilter(nxt))
        return {**memory, self.key: nxt, PREFIX + "phase": _phase(NOMINAL), PREFIX + "eps": np.asarray(0.0),
                PREFIX + "step": np.asarray(beta)}


def build_model_free(cfg: ModelFreeConfig, plant: PlantModel) -> ModelFreeLearner:
    """The model-free learner for a SISO ``plant`` (ConfigError naming ``name`` otherwise)."""
    if plant.n_inputs != 1 or plant.outputs != 1:
        raise ConfigError("name", f"model_free needs a single-input single-output plant, this one has m = "
                          f"{plant.n_inputs} inputs and p = {plant.outputs} outputs: the time-reversed probe "
                          "measures G^T only where J G J = G^T, which holds for a SISO time-invariant plant (and a "
                          "MIMO one only with symmetric Markov parameters)", "a plant with m = p = 1")
    if plant.n_samples - plant.shift < 1:
        raise ConfigError("name", f"a trial of {plant.n_samples} samples leaves no window for shift {plant.shift}")
    return ModelFreeLearner(plant.shape, plant.shift, cfg.probe_scale, cfg.probe_floor, cfg.step_scale,
                            make_qfilter(cfg.q_filter, 1.0 / plant.dt), plant.memory_key, plant.error_signal)


MODEL_FREE = LawSpec("model_free", ModelFreeConfig, build_model_free, needs_model=False,
                     description="model-free gradient ILC (adjoint and step measured by two probe trials)")
