"""The convergence and robustness check of an experiment's learner on its declared plant model, found by probing
the learner through its own contract (:mod:`ilcframe.learning.probe`); ``python -m ilcframe.learning check``
prints and draws it (:mod:`ilcframe.learning.check_cli`).

The learner (``learner.update(memory, record, k)``, :mod:`ilcframe.experiment`) is taken as a black box whose
update of the learned entry ``u = memory[plant.memory_key]`` (N, m) from the record's ``e =
signals[plant.error_signal]`` (N, p) is linear:

    u_{k+1} = Q u_k + (Q L) e_k                                   (lifted: Q (N m, N m), Q L (N m, N p))

which is every law of the form u_{k+1} = Q[u_k + L e_k] (P-type, PD-type, norm-optimal, inverse-model, each with
its zero-phase Q-filter). Column j of Q is the update's answer to the unit impulse u = e_j, e = 0; column j of
Q L its answer to u = 0, e = e_j (a synthetic TrialRecord carrying only ``plant.error_signal``; every other
memory entry keeps its ``initial()`` value). Linearity is verified, not assumed: superposition and homogeneity
on seeded random inputs at scales 1e-3, 1 and 1e3, a zero answer to zero inputs, the same answer at other trial
indices k, the same answer from the memory one update later (no state beyond u_k), and agreement with the probed
matrices. A law that fails any of them (a bounded or constrained update, a line search, a dead zone, a law over
several past trials) is refused naming the law.

Plant (``plant.lifted_model()``): G ((N - s) p, (N - s) m) maps u(0 .. N-s-1) to y(s .. N-1), s = ``plant.shift``;
e = r - y. Its first block column holds the Markov parameters h_s, h_{s+1}, ..., so G(z) = sum_{i>=s} h_i z^-i.

Frequency domain. The filters of a law over a finite record are not time-invariant at the edges; in the middle
of the record they are: the answers to impulses at n0 = N // 2 are the (non-causal) taps q_i, (ql)_i, i = t - n0,
of Q(z) = sum_i q_i z^-i and (Q L)(z). With every response on w = 2 pi k / n_fft (``freqresp_markov``; the
anti-causal taps through H(e^jw) = sum_{i>=0} h_i e^-jwi + conj(sum_{i>0} h_-i e^-jwi)),

    c(w) = sigma_max( Q(e^jw) - (Q L)(e^jw) G(e^jw) ) = sigma_max( Q (I - L G) ),     margin = 1 - max_w c(w),

reported over f = w / (2 pi dt) in Hz (:mod:`ilcframe.learning.frequency`). margin > 0 predicts monotone
convergence for long trials; margin < 0 names a band that is amplified every trial.

Lifted (the finite trial, exact on the model). e = r - G_full u, G_full (N p, N m) being G with zero rows for
y(0 .. s-1) and zero columns for the last s inputs u(N-s .. N-1), which reach no recorded error. Then

    u_{k+1} - u_inf = M (u_k - u_inf),     M = Q - (Q L) G_full = Q (I - L G_full)              (N m square)

When the law feeds those last s inputs into no other input (Q's block from them into u(0 .. N-s-1) is zero, e.g.
any law without a non-causal Q-filter) they are left out, as in :mod:`ilcframe.learning.convergence`: M = Q_r -
(Q L)_r G on u(0 .. N-s-1) ((N - s) m square; Q_r: Q's block there, (Q L)_r: its columns for e(s .. N-1)), frame
"reachable" (else frame "full"). Either way M is exact on the model. Verdict: rho(M) >= 1 diverges; rho(M) < 1
converges for every initial input, monotonically (||u_k - u_inf||_2 falls every trial) when ||M||_2 < 1. In the
reachable frame with p = m and G invertible, e_{k+1} - e_inf = G M G^-1 (e_k - e_inf), and ||G M G^-1||_2 < 1
makes the error's 2-norm fall every trial.

A zero-phase Q-filter over a finite record can have ||Q||_2 > 1 at the record's ends (the odd padding of
:mod:`ilcframe.learning.qfilter` continues the end samples' trend: ||Q||_2 is about 2). Then ||M||_2 >= 1 in
practice (I - L G is about I where G is small), the lifted test cannot call the law monotone, and the verdict
says that the growth is the record's ends' when the frequency-domain margin is positive.

Cost: N (m + p) calls of ``update`` for the lifted probes (a P/PD-type law at N = 2000: a couple of seconds),
then dense linear algebra on M (above 800 rows its spectral radius and 2-norm come from ARPACK, and its eigenvalues
are the 6 largest). ``--no-lifted`` keeps only the frequency-domain check (m + p calls).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ilcframe.errors import ConfigError, IlcError
from ilcframe.experiment import Experiment, Learner
from ilcframe.learning.convergence import _block_lower_triangular_size
from ilcframe.learning.frequency import freqresp_markov, monotone_margin
from ilcframe.learning.probe import LearnerOperators, estimate_probe_seconds, probe_learner
from ilcframe.learning.registry import PlantModel

__all__ = ["CheckResult", "LearnerOperators", "LiftedResult", "check_config", "check_experiment", "check_learner",
           "probe_learner"]

#: above this many rows the lifted spectral radius and 2-norm come from ARPACK instead of dense solvers
DENSE_MAX = 800
#: a lifted analysis (or an estimate of its probes) longer than this, s, is reported with a pointer to --no-lifted
SLOW_S = 5.0




@dataclass(frozen=True)
class LiftedResult:
    frame: str  # "reachable": M on u(0 .. N-s-1) (the law feeds the last s inputs back into none); "full": all N
    size: int  # rows of M
    spectral_radius: float
    norm_2: float
    q_norm_2: float  # ||Q||_2 of the law's Q alone, in the same frame (> 1: no L makes M a contraction)
    error_norm_2: float | None  # ||G M G^-1||_2 (reachable frame, G square and invertible), else None
    eig_method: str
    eigenvalues: np.ndarray  # all of M's, or the largest few (eig_method says which)
    tail_coupling: float  # ||block of Q from the last s inputs into the reachable ones||_2 (0: frame reachable)


@dataclass(frozen=True)
class CheckResult:
    experiment: str
    law: str
    n_samples: int
    n_inputs: int
    n_outputs: int
    dt: float
    shift: int
    freq_hz: np.ndarray  # (W,)
    curve: np.ndarray  # c(w) (W,)
    max_c: float
    peak_hz: float
    margin: float
    lifted: LiftedResult | None
    verdict: str  # monotone | converges_not_monotone | diverges | not_monotone (frequency domain only)
    verdict_text: str
    linearity_defect: float
    timings_s: dict[str, float]
    notes: list[str] = field(default_factory=list)


# ---------------------------------------------------------------------------------------------------- probing


def _n_fft(n_samples: int) -> int:
    return max(2048, 1 << math.ceil(math.log2(n_samples)))


def taps_response(taps: np.ndarray, n0: int, n_fft: int) -> tuple[np.ndarray, np.ndarray]:
    """(w, H) of the non-causal filter whose tap at lag i = t - n0 is ``taps[t]`` (N, r, c): H(e^jw) = sum_i
    taps_i e^-jwi, from the causal taps (lags 0 ..) and the anti-causal ones (lags 0, -1, ..) by freqresp_markov."""
    w, causal = freqresp_markov(taps[n0:], n_fft)
    _, anti = freqresp_markov(taps[n0::-1], n_fft)
    return w, causal + np.conj(anti) - taps[n0][None]


def plant_response(G: np.ndarray, plant: PlantModel, n_fft: int) -> tuple[np.ndarray, np.ndarray]:
    """(w, G(e^jw)) (W, p, m) from the lifted G's first block column: h_s, h_{s+1}, .. after s zero blocks."""
    n, p, m, s = plant.n_samples - plant.shift, plant.outputs, plant.n_inputs, plant.shift
    markov = np.concatenate([np.zeros((s, p, m)), G[:, :m].reshape(n, p, m)], axis=0)
    return freqresp_markov(markov, n_fft)


def _time_invariant(G: np.ndarray, plant: PlantModel, rtol: float = 1e-6) -> bool:
    """Whether G's block column at the middle input repeats its first block column (a block Toeplitz G)."""
    n, p, m = plant.n_samples - plant.shift, plant.outputs, plant.n_inputs
    j = n // 2
    first, mid = G[:(n - j) * p, :m], G[j * p:, j * m:(j + 1) * m]
    return float(np.abs(first - mid).max()) <= rtol * max(float(np.abs(first).max()), 1e-300)


def frequency_check(ops: LearnerOperators, G: np.ndarray, plant: PlantModel) -> tuple[np.ndarray, np.ndarray]:
    """(f in Hz (W,), c(w) (W,)) with c = sigma_max(Q - (Q L) G) on the mid-record filters."""
    n_fft = _n_fft(plant.n_samples)
    w, G_w = plant_response(G, plant, n_fft)
    _, Q_w = taps_response(ops.q_taps, ops.n0, n_fft)
    _, QL_w = taps_response(ops.ql_taps, ops.n0, n_fft)
    curve = np.linalg.svd(Q_w - QL_w @ G_w, compute_uv=False)[:, 0]
    return w / (2 * np.pi * plant.dt), curve


# ------------------------------------------------------------------------------------------------------- lifted


def _eigenvalues(M: np.ndarray) -> tuple[np.ndarray, str]:
    """M's eigenvalues: exact from the diagonal blocks of a block lower triangular M, dense up to DENSE_MAX rows,
    else the 6 largest in magnitude by ARPACK (dense if ARPACK does not converge)."""
    b = _block_lower_triangular_size(M)
    if b is not None:
        n = M.shape[0] // b
        eig = np.concatenate([np.linalg.eigvals(M[i * b:(i + 1) * b, i * b:(i + 1) * b]) for i in range(n)])
        return eig, f"block-triangular({b}), exact"
    if M.shape[0] <= DENSE_MAX:
        return np.linalg.eigvals(M), "dense"
    from scipy.sparse.linalg import ArpackNoConvergence, eigs

    try:
        v0 = np.random.default_rng(0).standard_normal(M.shape[0])
        return eigs(M, k=6, which="LM", return_eigenvectors=False, v0=v0, maxiter=20 * M.shape[0]), \
            "ARPACK (6 largest)"
    except ArpackNoConvergence:
        return np.linalg.eigvals(M), "dense (ARPACK did not converge)"


def _norm_2(M: np.ndarray) -> float:
    if min(M.shape) <= DENSE_MAX:
        return float(np.linalg.norm(M, 2))
    from scipy.sparse.linalg import svds

    v0 = np.random.default_rng(0).standard_normal(min(M.shape))
    return float(svds(M, k=1, return_singular_vectors=False, v0=v0)[0])


def _error_domain(G: np.ndarray, M: np.ndarray) -> float | None:
    """||G M G^-1||_2, or None when G is not square or not invertible to working precision."""
    from scipy.linalg import LinAlgError, LinAlgWarning, solve, solve_triangular

    if G.shape[0] != G.shape[1]:
        return None
    GM = G @ M
    try:
        if not np.triu(G, 1).any():  # lower triangular (a causal plant): invertible when its diagonal is
            if not np.all(np.diag(G) != 0):
                return None
            X = solve_triangular(G.T, GM.T, lower=False).T  # G M G^-1 = (G^-T (G M)^T)^T
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("error", LinAlgWarning)
                X = solve(G.T, GM.T).T
    except (LinAlgError, LinAlgWarning, ValueError):
        return None
    return _norm_2(X) if np.all(np.isfinite(X)) else None


def lifted_check(ops: LearnerOperators, G: np.ndarray, plant: PlantModel) -> LiftedResult:
    """rho, ||.||_2 and the eigenvalues of the lifted iteration matrix M (module docstring), ||Q||_2 and, in the
    reachable frame, ||G M G^-1||_2."""
    assert ops.Q is not None and ops.QL is not None
    s, m, p, N = plant.shift, plant.n_inputs, plant.outputs, plant.n_samples
    nr = (N - s) * m
    tail = ops.Q[:nr, nr:]
    coupling = float(np.linalg.norm(tail, 2)) if tail.size else 0.0
    if coupling <= 1e-12 * max(1.0, float(np.abs(ops.Q).max())):
        frame, Q = "reachable", ops.Q[:nr, :nr]
        M = Q - ops.QL[:nr, s * p:] @ G
        err = _error_domain(G, M)
    else:  # the whole input: e = r - G_full u, G_full zero on y(0 .. s-1) and on u(N-s .. N-1)
        frame, Q = "full", ops.Q
        G_full = np.zeros((N * p, N * m))
        G_full[s * p:, :nr] = G
        M = Q - ops.QL @ G_full
        err = None
    eig, method = _eigenvalues(M)
    return LiftedResult(frame=frame, size=M.shape[0], spectral_radius=float(np.abs(eig).max()), norm_2=_norm_2(M),
                        q_norm_2=_norm_2(Q), error_norm_2=err, eig_method=method, eigenvalues=eig,
                        tail_coupling=coupling)


# ---------------------------------------------------------------------------------------------------- the check


def _lifted_model(plant: PlantModel, experiment: str) -> np.ndarray:
    try:
        G = plant.lifted_model()
    except IlcError:
        raise
    except ValueError as e:
        raise ConfigError("experiment", f"experiment {experiment!r} declares a lifted model that does not fit its "
                          f"plant model: {e}") from None
    if G is None:
        raise ConfigError("experiment", f"experiment {experiment!r} declares no lifted model of its plant "
                          "(PlantModel.lifted): the check needs one")
    return G


def _lifted_verdict(L: LiftedResult, margin: float, peak_hz: float) -> tuple[str, str]:
    """(code, one line) from rho(M), ||M||_2 and the frequency-domain margin."""
    if L.spectral_radius >= 1.0:
        return "diverges", (f"diverges: rho(M) = {L.spectral_radius:.4g} >= 1, the error grows over trials (the band "
                            f"around {peak_hz:.3g} Hz by up to {1 - margin:.3g}x per trial)")
    if L.norm_2 < 1.0:
        text = (f"monotone convergence: ||M||_2 = {L.norm_2:.4g} < 1, the distance to the converged input falls every "
                "trial")
        if margin <= 0:
            text += (f" (on this trial length: c(w) exceeds 1 around {peak_hz:.3g} Hz, so a longer trial would not "
                     "be monotone)")
        return "monotone", text
    text = (f"converges (rho(M) = {L.spectral_radius:.4g} < 1) but not monotonically: ||M||_2 = {L.norm_2:.4g} "
            ">= 1, some input deviations grow for a trial")
    if margin > 0:
        text += f"; the growth comes from the record's ends (its interior is monotone, margin {margin:+.3g})"
        if L.q_norm_2 >= 1.0:
            text += f", where the law's Q alone has ||Q||_2 = {L.q_norm_2:.3g} (the Q-filter's edge padding)"
    else:
        text += f"; the band around {peak_hz:.3g} Hz grows by up to {1 - margin:.3g}x per trial first"
    return "converges_not_monotone", text


def check_learner(learner: Learner, plant: PlantModel, law: str = "learner", experiment: str = "experiment",
                  lifted: bool = True, announce: Callable[[str], None] | None = None) -> CheckResult:
    """The check of ``learner`` on ``plant``'s lifted model (ConfigError for a learner that is not linear or a
    plant without a lifted model). ``announce`` is told beforehand when the lifted probes will take long."""
    timings: dict[str, float] = {}
    notes: list[str] = []
    start = time.perf_counter()
    G = _lifted_model(plant, experiment)
    timings["model"] = time.perf_counter() - start
    if lifted and announce is not None:
        eta = estimate_probe_seconds(learner, plant, law)
        if eta > SLOW_S:
            announce(f"probing the lifted operators of {law!r}: {plant.n_samples * (plant.n_inputs + plant.outputs)} "
                     f"updates, about {eta:.0f} s (--no-lifted: the frequency-domain check only, in "
                     f"{eta / plant.n_samples:.2g} s)")
    ops = probe_learner(learner, plant, law, lifted=lifted)
    timings["probes"] = ops.seconds
    start = time.perf_counter()
    freq_hz, curve = frequency_check(ops, G, plant)
    timings["frequency"] = time.perf_counter() - start
    margin = monotone_margin(curve)
    peak = int(np.argmax(curve))
    if not _time_invariant(G, plant):
        notes.append("the lifted model is time-varying (not block Toeplitz): c(w) takes the plant's Markov parameters "
                     "from its first block column (the start of the trial); the lifted test uses all of G")
    res = None
    if lifted:
        start = time.perf_counter()
        res = lifted_check(ops, G, plant)
        timings["lifted"] = time.perf_counter() - start
        slow = timings["probes"] + timings["lifted"]
        if slow > SLOW_S:
            notes.append(f"the lifted part took {slow:.1f} s (N = {plant.n_samples}); --no-lifted skips it "
                         "(frequency-domain check only)")
        verdict, text = _lifted_verdict(res, margin, float(freq_hz[peak]))
        if res.frame == "full":
            notes.append(f"the law feeds the last {plant.shift} input(s), which reach no recorded error, back into "
                         f"the others (norm {res.tail_coupling:.2g}), so M acts on all {plant.n_samples} samples")
    elif margin > 0:
        verdict, text = "monotone", f"monotone in the frequency domain (margin {margin:+.3g}); lifted test skipped"
    else:
        verdict, text = "not_monotone", (f"not monotone: the band around {freq_hz[peak]:.3g} Hz grows by up to "
                                         f"{curve[peak]:.3g}x per trial (frequency domain; lifted test skipped)")
    return CheckResult(
        experiment=experiment, law=law, n_samples=plant.n_samples, n_inputs=plant.n_inputs,
        n_outputs=plant.outputs, dt=plant.dt, shift=plant.shift, freq_hz=freq_hz, curve=curve,
        max_c=float(curve[peak]), peak_hz=float(freq_hz[peak]), margin=margin, lifted=res, verdict=verdict,
        verdict_text=text, linearity_defect=ops.linearity_defect, timings_s=timings, notes=notes)


def _plant_model(exp: Experiment) -> PlantModel:
    declare = getattr(exp, "plant_model", None)
    name = getattr(exp, "name", type(exp).__name__)
    if not callable(declare):
        raise ConfigError("experiment", f"experiment {name!r} declares no plant model (a plant_model() method "
                          "returning ilcframe.learning.registry.PlantModel with a lifted model): the check needs one")
    plant = declare()
    if not isinstance(plant, PlantModel):
        raise ConfigError("experiment", f"experiment {name!r}'s plant_model() returned {type(plant).__name__}, "
                          "not a PlantModel")
    return plant


def check_experiment(exp: Experiment, law: str | None = None, lifted: bool = True,
                     announce: Callable[[str], None] | None = None) -> CheckResult:
    """The check of ``exp.learner`` on ``exp.plant_model()``."""
    plant = _plant_model(exp)
    name = getattr(exp, "name", type(exp).__name__)
    return check_learner(exp.learner, plant, law or type(exp.learner).__name__, name, lifted, announce)


def _law_name(cfg: Any) -> str | None:
    section = cfg.get("learner") if hasattr(cfg, "get") else None
    name = section.get("name") if hasattr(section, "get") else None
    return name if isinstance(name, str) else None


def check_config(cfg: Any, lifted: bool = True, announce: Callable[[str], None] | None = None) -> CheckResult:
    """Build the experiment ``cfg.experiment_name`` names (through the experiments registry) and check its learner."""
    from ilcframe.experiment import build_experiment

    exp = build_experiment(cfg)
    try:
        return check_experiment(exp, _law_name(cfg), lifted, announce)
    finally:
        close = getattr(exp, "close", None)
        if callable(close):
            close()


# ------------------------------------------------------------------------------------------------------ reports
