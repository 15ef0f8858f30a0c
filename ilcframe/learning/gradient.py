"""Optimisation-based (secant-gradient) ILC for the torque-controlled finger (SPEC §1, Section IV, eqs. 8–9).

Cost per time (eq. 8), object pose error e_O,k = x_Od - x_O,k, W positive definite:

    J_k(t) = 1/2 e_O,k(t+1)^T W e_O,k(t+1),        t = 0 .. N-1

(J(t) reads the error one sample after the torque tau(t) acts; e_O(N) is padded as in ``laws``: "hold" repeats
e_O(N-1), "zero" uses 0.)

Update (eq. 9), per time t:

    DJ_k(t)      = (J_k(t) - J_{k-1}(t)) / |J_1(t)|
    Dtau_k(t)    = (tau_k(t) - tau_{k-1}(t)) / |tau_1(t)|
    g_k(t)       = A[ DJ_k / Dtau_k ](t)          (secant gradient, smoothed over time, see below)
    tau_{k+1}(t) = tau_k(t) - Q[ kLT g_k ](t)     where active(t): |DJ_k(t)| > eps_J and Dtau_k(t) != 0
    tau_{k+1}(t) = tau_k(t)                       elsewhere
    tau_{k+1}    = range_rule(tau_k, tau_{k+1})   (quasi-static: stay inside [tau_min, tau_max];
                                                   dynamic / caging: stay outside it)

Normalisation by trial 1 and its guards. The quotient DJ/Dtau equals (dJ/dtau) |tau_1(t)| / |J_1(t)|:
normalising by trial 1 rescales the step per time so that kLT is dimensionless. The paper divides by tau_1(t)
itself; we divide by its magnitude, because a negative tau_1(t) would flip the sign of the gradient estimate
and turn the descent step into an ascent step. A zero (or tiny) denominator is replaced by a floor,
``rel_floor`` times the largest magnitude of that trial-1 signal over the record; a trial-1 signal that is
zero at every t (max magnitude <= 1e-150) is not normalised at all (denominator 1). A step that still
overflows raises an error naming the sample.

Dtau_k(t) = 0, i.e. |Dtau_k(t)| <= ``eps_tau`` (default 1e-12: Dtau is relative to |tau_1|, so this is zero up
to rounding; a tinier nonzero change would give an arbitrarily large secant), leaves no secant at t: no update
there, and the sample is left out of the smoothing.

"Adams–Moulton schemes" (``smoothing``). The paper says only that the quotient is computed "using the
Adams–Moulton schemes". Adams–Moulton formulas are implicit multistep quadrature rules; the two-point one is
the trapezoidal rule, which takes the mean of a sampled function over an interval as the average of its end
values. We apply it to the per-time secant quotient q(t) = DJ(t)/Dtau(t): g(t) is the trapezoidal mean of q
over the two intervals adjacent to t, [t-1, t+1],

    g(t) = ( q(t-1) + 2 q(t) + q(t+1) ) / 4           ("trapezoidal", the default)

with the weight of a neighbour that is missing (record end) or has no secant (Dtau = 0) dropped and the
remaining weights rescaled to sum to 1 (so g(0) = (2 q(0) + q(1)) / 3). Why: the raw quotient of two noisy
differences (camera noise in J, small Dtau) jumps from sample to sample; this average is symmetric (zero
phase, so it adds no lag on top of the zero-phase Q) and its response cos^2(w T / 2) damps exactly the
sample-to-sample alternation. "none" uses g = q.

Multiple channels: tau may be (N, m) with J (N,) (one cost for all) or (N, m); the secant is then taken
channel by channel (coordinate-wise), which estimates dJ/dtau_i only when the channels' changes are
independent. The paper's torque finger has a single joint, (N,).

Order of operations: the step kLT g is set to 0 where inactive *before* the Q-filter (so no undefined secant
enters it), filtered, then the inactive samples are held again after it (the filter smears neighbours into
them).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ilcframe.learning._validate import LearningInputError, as_signal, restore, same_shape, weight_matrix
from ilcframe.learning.laws import shift_ahead

RangeRule = Callable[[np.ndarray, np.ndarray], np.ndarray]
_NEGLIGIBLE = 1e-150


def cost_per_time(e_O: np.ndarray, W: object, pad: str = "hold") -> np.ndarray:
    """J(t) = 1/2 e_O(t+1)^T W e_O(t+1) (eq. 8). e_O: (N, n) time-first (n = 3: x, y, angle) or (N,);
    W: (n, n) symmetric positive definite (or a scalar / diagonal (n,)); pad fills e_O(N). Returns J (N,)."""
    e, _ = as_signal(e_O, "e_O")
    w = weight_matrix(W, e.shape[1], "W", definite=True)
    e_next = shift_ahead(e, pad)
    return 0.5 * np.einsum("ti,ij,tj->t", e_next, w, e_next)


def _normaliser(x1: np.ndarray, rel_floor: float) -> np.ndarray:
    """|x1|, entries below rel_floor * max|x1| (per channel) raised to that floor; ones where x1 is all 0."""
    mag = np.abs(x1)
    scale = mag.max(axis=0, keepdims=True)
    out = np.maximum(mag, rel_floor * scale)
    # a trial-1 signal that is zero to within 1e-150 (far below any physical torque or cost) counts as zero;
    # dividing by it would only overflow
    return np.where(scale > _NEGLIGIBLE, out, 1.0)


def _smooth_none(q: np.ndarray, valid: np.ndarray) -> np.ndarray:
    return np.where(valid, q, 0.0)


def _smooth_trapezoidal(q: np.ndarray, valid: np.ndarray) -> np.ndarray:
    w = valid.astype(float)
    qv = np.where(valid, q, 0.0)
    pad_q = np.pad(qv, ((1, 1), (0, 0)))
    pad_w = np.pad(w, ((1, 1), (0, 0)))
    num = 0.25 * pad_q[:-2] + 0.5 * pad_q[1:-1] + 0.25 * pad_q[2:]
    den = 0.25 * pad_w[:-2] + 0.5 * pad_w[1:-1] + 0.25 * pad_w[2:]
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)


#: smoothing name -> function (quotient (N, m), valid mask (N, m)) -> smoothed gradient (N, m)
SMOOTHERS: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    "trapezoidal": _smooth_trapezoidal,
    "none": _smooth_none,
}


@dataclass(frozen=True)
class GradientStep:
    """Everything one eq.-9 update computed; arrays have the shape of tau_k ((N,) or (N, m)).

    tau_next: the torque for trial k+1 (after the range rule); candidate: before the range rule;
    step: Q[kLT g] (0 where inactive before filtering); gradient: g (smoothed DJ/Dtau); dJ, dtau: the
    normalised differences; active: where the update was performed (before the range rule);
    kept_by_range: where the range rule kept tau_k.
    """

    tau_next: np.ndarray
    candidate: np.ndarray
    step: np.ndarray
    gradient: np.ndarray
    dJ: np.ndarray
    dtau: np.ndarray
    active: np.ndarray
    kept_by_range: np.ndarray


def gradient_step_info(
    tau_k: np.ndarray,
    tau_km1: np.ndarray,
    tau_1: np.ndarray,
    J_k: np.ndarray,
    J_km1: np.ndarray,
    J_1: np.ndarray,
    kLT: float,
    eps_J: float,
    qfilter: Callable[[np.ndarray], np.ndarray] | None = None,
    range_rule: RangeRule | None = None,
    *,
    smoothing: str = "trapezoidal",
    eps_tau: float = 1e-12,
    rel_floor: float = 1e-6,
) -> GradientStep:
    """The eq.-9 update with its intermediate signals (module docstring). tau_*: (N,) or (N, m), same shape;
    J_*: (N,) or the shape of tau; kLT > 0; eps_J >= 0; qfilter: callable on (N,)/(N, m) or None (identity);
    range_rule(tau_k, candidate) -> tau_next or None."""
    if not (np.isfinite(kLT) and kLT > 0):
        raise LearningInputError(f"step length kLT must be a positive number, got {kLT!r}")
    if not (np.isfinite(eps_J) and eps_J >= 0):
        raise LearningInputError(f"eps_J must be >= 0, got {eps_J!r}")
    if not (eps_tau >= 0 and rel_floor > 0):
        raise LearningInputError(f"need eps_tau >= 0 and rel_floor > 0, got {eps_tau!r}, {rel_floor!r}")
    if smoothing not in SMOOTHERS:
        raise LearningInputError(f"smoothing '{smoothing}' is unknown; allowed: {sorted(SMOOTHERS)}")
    tk, was_1d = as_signal(tau_k, "tau_k")
    tkm1, _ = as_signal(tau_km1, "tau_km1")
    t1, _ = as_signal(tau_1, "tau_1")
    same_shape(tk, tkm1, "tau_k", "tau_km1")
    same_shape(tk, t1, "tau_k", "tau_1")
    costs = []
    for name, J in (("J_k", J_k), ("J_km1", J_km1), ("J_1", J_1)):
        j, _ = as_signal(J, name)
        if j.shape[0] != tk.shape[0] or j.shape[1] not in (1, tk.shape[1]):
            raise LearningInputError(
                f"{name} has shape {np.shape(J)}; expected ({tk.shape[0]},) or {tk.shape} to match tau_k"
            )
        costs.append(j)
    jk, jkm1, j1 = costs

    dJ = np.broadcast_to((jk - jkm1) / _normaliser(j1, rel_floor), tk.shape)
    dtau = (tk - tkm1) / _normaliser(t1, rel_floor)
    valid = np.abs(dtau) > eps_tau
    quotient = np.where(valid, dJ / np.where(valid, dtau, 1.0), 0.0)
    grad = SMOOTHERS[smoothing](quotient, valid)
    active = valid & (np.abs(dJ) > eps_J)

    raw = np.where(active, kLT * grad, 0.0)
    if not np.all(np.isfinite(raw)):
        t_bad = int(np.argwhere(~np.isfinite(raw))[0][0])
        raise LearningInputError(
            f"gradient step is not finite at sample t = {t_bad}: the secant DJ/Dtau overflowed "
            "(tau_k - tau_km1 tiny against a huge DJ); raise eps_tau to skip such samples"
        )
    step = raw if qfilter is None else np.asarray(qfilter(raw), dtype=float).reshape(raw.shape)
    candidate = np.where(active, tk - step, tk)
    if range_rule is None:
        tau_next = candidate
    else:
        # the hook sees the caller's shapes ((N,) stays (N,))
        ruled = range_rule(restore(tk, was_1d), restore(candidate, was_1d))
        tau_next, _ = as_signal(np.reshape(ruled, tk.shape), "range_rule output")
    kept = active & (tau_next == tk) & (candidate != tk)
    return GradientStep(
        tau_next=restore(tau_next, was_1d),
        candidate=restore(candidate, was_1d),
        step=restore(step, was_1d),
        gradient=restore(grad, was_1d),
        dJ=restore(np.array(dJ), was_1d),
        dtau=restore(dtau, was_1d),
        active=restore(active, was_1d),
        kept_by_range=restore(kept, was_1d),
    )


def gradient_step(*args: Any, **kwargs: Any) -> np.ndarray:
    """tau_{k+1} by eq. 9: the ``tau_next`` of :func:`gradient_step_info`, which takes the same arguments; the shape
    of tau_k."""
    return gradient_step_info(*args, **kwargs).tau_next


# ---------------------------------------------------------------------------------------------- range rules


def _bounds(lo: object, hi: object) -> tuple[np.ndarray, np.ndarray]:
    lo_a = np.asarray(lo, dtype=float)
    hi_a = np.asarray(hi, dtype=float)
    try:
        lo_b, hi_b = np.broadcast_arrays(lo_a, hi_a)
    except ValueError as exc:
        raise LearningInputError(
            f"torque range: lo {lo_a.shape} and hi {hi_a.shape} do not broadcast"
        ) from exc
    bad = np.argwhere(lo_b > hi_b)
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        raise LearningInputError(
            f"torque range has lo > hi at index {idx} ({lo_b[idx]} > {hi_b[idx]}); pass tau_min as lo"
        )
    return lo_a, hi_a


def _fit(x: np.ndarray, shape: tuple[int, ...], name: str) -> np.ndarray:
    """Broadcast a bound, scalar or time-first (N,) / (N, 1) / (N, m), to a (N, m) or (N,) torque shape."""
    if x.ndim == 1 and len(shape) == 2:
        x = x[:, None]
    try:
        return np.broadcast_to(x, shape)
    except ValueError as exc:
        raise LearningInputError(f"{name} of shape {x.shape} does not fit torques of shape {shape}") from exc


def _pair(tau_k: object, candidate: object) -> tuple[np.ndarray, np.ndarray]:
    tau_k, candidate = np.asarray(tau_k, dtype=float), np.asarray(candidate, dtype=float)
    if tau_k.shape != candidate.shape:
        raise LearningInputError(
            f"range rule: tau_k has shape {tau_k.shape} but the candidate has {candidate.shape}; "
            "they must match"
        )
    return tau_k, candidate


@dataclass(frozen=True)
class InsideRange:
    """Quasi-static rule: keep tau_k(t) where the candidate leaves [lo(t), hi(t)] (bounds inclusive)."""

    lo: np.ndarray
    hi: np.ndarray

    def keep(self, candidate: np.ndarray) -> np.ndarray:
        lo = _fit(self.lo, candidate.shape, "lo")
        hi = _fit(self.hi, candidate.shape, "hi")
        return (candidate < lo) | (candidate > hi)

    def __call__(self, tau_k: np.ndarray, candidate: np.ndarray) -> np.ndarray:
        tau_k, candidate = _pair(tau_k, candidate)
        return np.where(self.keep(candidate), tau_k, candidate)


@dataclass(frozen=True)
class OutsideRange:
    """Dynamic (and caging) rule: keep tau_k(t) where the candidate enters [lo(t), hi(t)] (inclusive)."""

    lo: np.ndarray
    hi: np.ndarray

    def keep(self, candidate: np.ndarray) -> np.ndarray:
        lo = _fit(self.lo, candidate.shape, "lo")
        hi = _fit(self.hi, candidate.shape, "hi")
        return (candidate >= lo) & (candidate <= hi)

    def __call__(self, tau_k: np.ndarray, candidate: np.ndarray) -> np.ndarray:
        tau_k, candidate = _pair(tau_k, candidate)
        return np.where(self.keep(candidate), tau_k, candidate)


@dataclass(frozen=True)
class PerSampleRule:
    """InsideRange where ``quasi_static(t)`` is True, OutsideRange elsewhere (bool (N,) or (N, m))."""

    quasi_static: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    def __call__(self, tau_k: np.ndarray, candidate: np.ndarray) -> np.ndarray:
        tau_k, candidate = _pair(tau_k, candidate)
        qs = _fit(self.quasi_static, candidate.shape, "mask_quasi_static")
        keep = np.where(
            qs, InsideRange(self.lo, self.hi).keep(candidate), OutsideRange(self.lo, self.hi).keep(candidate)
        )
        return np.where(keep, tau_k, candidate)


def inside_range(lo: object, hi: object) -> InsideRange:
    """Range rule for quasi-static parts. lo, hi: tau_min, tau_max, scalars or time-first (N,) / (N, m)."""
    return InsideRange(*_bounds(lo, hi))


def outside_range(lo: object, hi: object) -> OutsideRange:
    """Range rule for dynamic (beyond tau_max) and caging (below tau_min) parts."""
    return OutsideRange(*_bounds(lo, hi))


def per_sample_rule(mask_quasi_static: object, lo: object, hi: object) -> PerSampleRule:
    """Combined rule: inside the range where mask_quasi_static(t), outside it elsewhere."""
    mask = np.asarray(mask_quasi_static)
    if mask.dtype != bool:
        raise LearningInputError(f"mask_quasi_static must be a boolean array, got dtype {mask.dtype}")
    return PerSampleRule(mask, *_bounds(lo, hi))
