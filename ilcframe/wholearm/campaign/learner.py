"""The combined whole-arm learner: PD-type ILC for the velocity finger, optimisation-based ILC for the torque
finger (SPEC §1 "Iterative learning control", seed 001 Section IV; eqs. 6-9).

Per sample t the plan names the velocity finger V(t) and the torque finger T(t) = 1 - V(t); the roles swap at
the plan's control-mode swaps. The memory holds one feedforward signal per role, indexed by time:

Velocity finger (eqs. 6-7), on each run of constant V separately (a swap changes which joint the error is on):

    u_k(t)       = kP e_k(t) + kD edot_k(t) + tau_V,k(t)         (the rig's servo; e_k = theta_Vd - theta_V,k)
    tau_V,k+1(t) = Qv[ tau_V,k(t) + kLP e_k(t+1) + kLD (e_k(t+1) - e_k(t)) ],   tau_V,1 = 0

(e_k from the encoder; Qv an optional zero-phase low-pass, off by default as in the paper; the error after a run's
last sample is held, ``ilcframe.learning.laws``).

Torque finger (eqs. 8-9), e_O,k = x_Od - x_O,k from the camera (never the simulator's state), W = diag(W_diag):

    J_k(t)        = 1/2 e_O,k(t+1)^T W e_O,k(t+1)
    tau_T,k+1(t)  = tau_T,k(t) - Q[ kLT DJ_k(t) / Dtau_T,k(t) ],   DJ, Dtau normalised by trial 1
                    (``ilcframe.learning.gradient``: the trapezoidal "Adams-Moulton" secant, eps_J, the floors)

- trials 1 and 2 use the plan's two different torques (the first secant needs them); the first eq.-9 update
  follows trial 2. "Trial" counts successful trials: a failed trial changes nothing (the manager keeps the memory);
- the update is applied per learning segment (a run of one torque finger in one manipulation mode) with Q run on
  that segment only, so neither the smoothing nor Q mixes the two fingers' torques or the modes;
- range rules: a quasi-static sample keeps tau_T,k(t) where the candidate leaves [tau_min, tau_max]; a dynamic
  (or, with ``learn_caging``, caging) sample keeps it where the candidate enters the range; a sample whose planned
  range is missing (NaN) is not updated; no candidate may exceed the motor limit |tau| <= tau_limit;
- caging parts do not learn by default (the paper: the fingers only confine the object there);
- beyond the paper (config keys, off in the dataclass defaults): ``max_step_Nm`` clips the per-trial step
  |tau_T,k+1 - tau_T,k| (a trust region), ``cost_horizon_s`` = H replaces J(t) by its mean over [t, t + H),
  ``eps_tau`` skips secants over a tiny torque change, ``secant_memory`` picks the secant's older point;
- constant-torque windows (dynamic parts and the quasi-static lead before them): the torque is one constant c per
  window, learned by the same secant law on scalars, with the window's cost
  J_w = mean of J(t) over the window and ``dynamic_cost_lag_s`` after it ("window_mean", since the push acts on the
  motion that follows) or J at the window's end + lag ("window_end"); c is kept if it would break the range rule
  at any sample of the window (inside where the window is quasi-static, outside where it is dynamic). With
  ``push_constant: split`` the quasi-static lead and the dynamic push are two constants: the lead keeps the
  quasi-static rule at every sample, the push is bound only at the samples with a known range where the plan's own
  trial-1 push obeys the dynamic rule (the object in flight has no range; where the planned push itself lies
  inside the range the rule says nothing the plan did not already break), so a heavier object can get a harder
  push without tipping it early in the lead.

Memory (every array finite; everything the law needs, so ``update`` is pure and a resume exact):
``tau_V`` (N,), ``tau_T`` (N,) the torques of the next trial; ``tau_T_second`` (N,) the plan's trial-2 torque;
``tau_T_prev`` (N,), ``J_prev`` (N,) the secant's older point (the previous successful trial, or with
``secant_memory: last_distinct`` where the torque did not change at t, the latest trial whose torque differs);
``tau_T_first``, ``J_first`` (N,) those of the first; ``n_updates`` (1,) successful trials learned from;
``reference_digest`` (32,) uint8 sha256 of the reference, checked on every update.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ilcframe.errors import PlanMismatchError
from ilcframe.experiment import Memory
from ilcframe.learning.gradient import cost_per_time, gradient_step_info
from ilcframe.learning.laws import pd_type
from ilcframe.learning.qfilter import ZeroPhaseLowPass
from ilcframe.signals import TrialRecord
from ilcframe.wholearm.campaign.config import LowPassConfig, WholeArmLearnerConfig
from ilcframe.wholearm.campaign.reference import Reference
from ilcframe.wholearm.mechanics.modes import ManipulationMode

Filter = Callable[[np.ndarray], np.ndarray]
#: the record signals the learner reads
VELOCITY_ERROR = "velocity_finger_error"
OBJECT_ERROR = "object_error_measured"


def make_lowpass(cfg: LowPassConfig, fs_hz: float) -> Filter | None:
    """The zero-phase Q-filter of a config (None when switched off)."""
    if cfg.cutoff_hz is None:
        return None
    return ZeroPhaseLowPass(order=cfg.order, cutoff_hz=cfg.cutoff_hz, fs_hz=fs_hz)


def _filtered(q: Filter | None, x: np.ndarray) -> np.ndarray:
    # a run of a few samples has no frequency content to speak of; leave it as it is
    if q is None or x.shape[0] < 4:
        return x
    return np.asarray(q(x), dtype=float)


def forward_mean(x: np.ndarray, h: int) -> np.ndarray:
    """y(t) = mean of x over [t, min(t + h, N)) for x (N,): the cost still to come within h samples."""
    c = np.r_[0.0, np.cumsum(x)]
    n = x.shape[0]
    stop = np.minimum(np.arange(n) + h, n)
    return (c[stop] - c[:n]) / (stop - np.arange(n))


class RangeRule:
    """Eq. 9's range rules on a slice: keep tau_k where the candidate breaks the rule of its sample's mode, where
    the planned range is missing, or where |candidate| > tau_limit. lo, hi (n,), quasi_static (n,) bool.
    With ``max_step`` (N m) the step is first clipped to +-max_step (a trust region; not in the paper)."""

    def __init__(
        self, lo: np.ndarray, hi: np.ndarray, quasi_static: np.ndarray, tau_limit: float, max_step: float | None = None
    ):
        self.lo, self.hi, self.qs, self.limit, self.max_step = lo, hi, quasi_static, tau_limit, max_step
        self.known = np.isfinite(lo) & np.isfinite(hi)

    def clip(self, tau_k: np.ndarray, candidate: np.ndarray) -> np.ndarray:
        if self.max_step is None:
            return candidate
        return tau_k + np.clip(candidate - tau_k, -self.max_step, self.max_step)

    def violated(self, candidate: np.ndarray) -> np.ndarray:
        """(n,) bool: where ``candidate`` (n,) may not be applied."""
        with np.errstate(invalid="ignore"):
            inside = (candidate >= self.lo) & (candidate <= self.hi)
        breaks = np.where(self.qs, ~inside, inside)
        return ~self.known | breaks | (np.abs(candidate) > self.limit)

    def __call__(self, tau_k: np.ndarray, candidate: np.ndarray) -> np.ndarray:
        candidate = self.clip(tau_k, candidate)
        return np.where(self.violated(candidate), tau_k, candidate)


class WholeArmLearner:
    """The trial manager's Learner for the whole-arm experiment (module docstring)."""

    def __init__(self, cfg: WholeArmLearnerConfig, ref: Reference, tau_limit: float):
        self.cfg, self.ref, self.tau_limit = cfg, ref, float(tau_limit)
        fs = 1.0 / ref.dt
        self.qv = make_lowpass(cfg.velocity_q_filter, fs)
        self.qt = make_lowpass(cfg.torque_q_filter, fs)
        self.W = np.diag(np.asarray(cfg.W_diag, dtype=float))
        self.digest = np.frombuffer(bytes.fromhex(ref.digest()), dtype=np.uint8).copy()
        self.lag = round(cfg.dynamic_cost_lag_s / ref.dt)
        self.horizon = max(1, round(cfg.cost_horizon_s / ref.dt))

    # ------------------------------------------------------------------------------------------ contract
    def initial(self) -> Memory:
        n, r = self.ref.n, self.ref
        return {
            "tau_V": np.zeros(n),
            "tau_T": r.tau_T_first.astype(float).copy(),
            "tau_T_second": r.tau_T_second.astype(float).copy(),
            "tau_T_prev": np.zeros(n),
            "J_prev": np.zeros(n),
            "tau_T_first": np.zeros(n),
            "J_first": np.zeros(n),
            "n_updates": np.zeros(1),
            "reference_digest": self.digest.copy(),
        }

    def update(self, memory: Memory, record: TrialRecord, k: int) -> Memory:
        """The memory for the next trial from this trial's record (pure; see the module docstring)."""
        self._check(memory, record)
        e_V = np.asarray(record.signals[VELOCITY_ERROR], dtype=float).reshape(self.ref.n)
        e_O = np.asarray(record.signals[OBJECT_ERROR], dtype=float).reshape(self.ref.n, 3)
        J = self.cost(e_O)
        tau_T = memory["tau_T"]
        done = int(memory["n_updates"][0])
        out = dict(memory)
        out["tau_V"] = self.velocity_update(memory["tau_V"], e_V)
        if done == 0:
            out["tau_T"] = memory["tau_T_second"].copy()
            out["tau_T_first"], out["J_first"] = tau_T.copy(), J
        else:
            out["tau_T"] = self.torque_update(
                tau_T, memory["tau_T_prev"], memory["tau_T_first"], J, memory["J_prev"], memory["J_first"]
            )
        out["tau_T_prev"], out["J_prev"] = self._secant_memory(memory, tau_T, J, out["tau_T"], done)
        out["n_updates"] = np.array([done + 1.0])
        return out

    # ------------------------------------------------------------------------------------------ the laws
    def cost(self, e_O: np.ndarray) -> np.ndarray:
        """Eq. 8 per time, J (N,) from the measured pose error e_O (N, 3); a NaN error (no measurement yet)
        counts as zero cost. With ``cost_horizon_s`` > 0, J(t) is the mean of eq. 8's J over [t, t + H)."""
        J = cost_per_time(np.nan_to_num(e_O, nan=0.0), self.W)
        return forward_mean(J, self.horizon) if self.horizon > 1 else J

    def velocity_update(self, tau_V: np.ndarray, e_V: np.ndarray) -> np.ndarray:
        """Eq. 7 on each run of constant velocity finger; (N,) in and out."""
        out = np.empty_like(tau_V)
        for s in self.ref.role_segments():
            nxt = pd_type(tau_V[s], e_V[s], self.cfg.kLP, self.cfg.kLD)
            out[s] = _filtered(self.qv, nxt)
        return out

    def torque_update(self, tau_k, tau_km1, tau_1, J_k, J_km1, J_1) -> np.ndarray:
        """Eq. 9 with the range rules, per learning segment and per constant-torque window; (N,) each."""
        r, c = self.ref, self.cfg
        out = tau_k.copy()
        qs = r.mode == ManipulationMode.QUASI_STATIC
        for s in r.learning_segments():
            caging = r.mode[s.start] == ManipulationMode.CAGING
            if r.constant_torque[s.start] or (caging and not c.learn_caging):
                continue
            rule = RangeRule(r.tau_lo[s], r.tau_hi[s], qs[s], self.tau_limit, c.max_step_Nm)
            step = gradient_step_info(
                tau_k[s],
                tau_km1[s],
                tau_1[s],
                J_k[s],
                J_km1[s],
                J_1[s],
                c.kLT,
                c.eps_J,
                (lambda x: _filtered(self.qt, x)),
                rule,
                smoothing=c.smoothing,
                rel_floor=c.rel_floor,
                eps_tau=c.eps_tau,
            )
            out[s] = step.tau_next
        for w in self._windows():
            out[w] = self._window_update(w, tau_k, tau_km1, tau_1, J_k, J_km1, J_1, qs)
        return out

    # ------------------------------------------------------------------------------------------ helpers
    def _secant_memory(self, memory: Memory, tau_k: np.ndarray, J_k: np.ndarray, tau_next: np.ndarray, done: int):
        """The secant's older point for the next update: trial k where tau changes at t (and always under
        "last_two" or before the first update), else the stored older point."""
        if self.cfg.secant_memory == "last_two" or done == 0:
            return tau_k.copy(), J_k.copy()
        moved = tau_next != tau_k
        return np.where(moved, tau_k, memory["tau_T_prev"]), np.where(moved, J_k, memory["J_prev"])

    def _windows(self) -> list[slice]:
        """Constant-torque windows: learning segments flagged constant (merged across a mode change inside)."""
        segs = [s for s in self.ref.learning_segments() if self.ref.constant_torque[s.start]]
        if self.cfg.push_constant == "split":  # one constant per mode: the lead and the push apart
            return segs
        merged: list[slice] = []
        for s in segs:
            if merged and merged[-1].stop == s.start:
                merged[-1] = slice(merged[-1].start, s.stop)
            else:
                merged.append(s)
        return merged

    def window_cost(self, w: slice, J: np.ndarray) -> float:
        """The cost of a constant-torque window (module docstring), from J (N,)."""
        stop = min(w.stop + self.lag, J.shape[0])
        if self.cfg.dynamic_cost == "window_end":
            return float(J[stop - 1])
        return float(np.mean(J[w.start : stop]))

    def _window_update(self, w, tau_k, tau_km1, tau_1, J_k, J_km1, J_1, qs) -> float:
        r, c = self.ref, self.cfg
        rule = RangeRule(r.tau_lo[w], r.tau_hi[w], qs[w], self.tau_limit, c.max_step_Nm)
        ck = tau_k[w.start]
        binding = self._binding(w, rule, qs)

        def whole_window(tau: np.ndarray, cand: np.ndarray) -> np.ndarray:
            # one constant for the window: refused if any binding sample of the window refuses it
            cand = rule.clip(tau, cand)
            refused = rule.violated(np.full(w.stop - w.start, cand[0]))[binding].any() or abs(cand[0]) > self.tau_limit
            return np.array([ck]) if refused else cand

        step = gradient_step_info(
            np.array([ck]),
            np.array([tau_km1[w.start]]),
            np.array([tau_1[w.start]]),
            np.array([self.window_cost(w, J_k)]),
            np.array([self.window_cost(w, J_km1)]),
            np.array([self.window_cost(w, J_1)]),
            c.kLT,
            c.eps_J,
            None,
            whole_window,
            smoothing="none",
            rel_floor=c.rel_floor,
            eps_tau=c.eps_tau,
        )
        return float(step.tau_next[0])

    def _binding(self, w: slice, rule: RangeRule, qs: np.ndarray) -> np.ndarray:
        """(n,) bool: the samples of window ``w`` whose range rule binds its constant (module docstring)."""
        every = np.ones(w.stop - w.start, dtype=bool)
        if self.cfg.push_constant != "split" or qs[w].all():
            return every
        plan_ok = ~rule.violated(np.full(w.stop - w.start, self.ref.tau_T_first[w.start]))
        return np.where(qs[w], every, plan_ok)

    def _check(self, memory: Memory, record: TrialRecord) -> None:
        digest = memory.get("reference_digest")
        if digest is None or not np.array_equal(digest, self.digest):
            raise PlanMismatchError(
                "the learner memory was learned on another plan/reference than the one configured now "
                "(reference_digest differs); resume with the plan the run started with, or start a new run"
            )
        for name in (VELOCITY_ERROR, OBJECT_ERROR):
            if name not in record.signals:
                raise KeyError(f"the whole-arm learner needs the record signal '{name}'")
