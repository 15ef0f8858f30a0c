"""What ``hand_ilc``'s learners know of the loop: the believed closed loop lifted over a trial, and the hand's
inertia-weighted PD-type law ``pd_type_inertia``.

The believed loop
-----------------
The controllers' model of one finger (n joints) is M(q) qdd + N(q, qd) = tau (no mass scale, no friction). Each
controller cancels M and N with that model and adds the learned feedforward torque u(t) (:mod:`ilcframe.hand.lq`,
:mod:`ilcframe.hand.pid`):

    LQ:   tau = M(q) (-K(t) x + k(t)) + N(q, qd) + u(t),                       x = [q; qd]
    PID:  tau = M(q) (qdd_d + K_P e + K_I a + K_D edot) + N(q, qd) + u(t),     x = [q; qd; a],  adot = e = q_d - q

so on the model qdd = (the controller's acceleration command) + M(q)^-1 u(t), which is linear in x:

    xdot = A(t) x + B(q) u(t) + (reference terms),   y = q = C x
    LQ:   A(t) = [[0, I], [-K(t)]]                  B(q) = [0; M(q)^-1]          (K(t): the Riccati gains, (n, 2n))
    PID:  A    = [[0, I, 0], [-K_P, -K_D, K_I], [-I, 0, 0]]   B(q) = [0; M(q)^-1; 0]

(the PID's anti-windup clamp, ``controller.integral_limit``, is taken as not engaged). The only nonlinearity left
is M(q)^-1 where u enters; taken along a joint path q(t) the loop is linear time-varying. Along the path the
model follows under a feedforward u_0 this is the loop's Jacobian dq/du at u_0, up to the term
B d(M(q)^-1 u_0)/dq dq, which vanishes at u_0 = 0 and is neglected otherwise. The lifted model G
(:meth:`HandILCExperiment.plant_model <ilcframe.hand.campaign.HandILCExperiment.plant_model>`) takes it along the
reference q_d(t); the model's path meets q_d once the initial error (q(0) = 0 != q_d(0)) has died out: after
~0.3 s under LQ, while the PID's slow integral modes leave it a few per cent off for seconds. ``linearised``
takes it along a recorded path.

Sampling. The feedforward table u(0 .. N-1) on the output grid t_i = t0 + i dt is read by the controllers through
:class:`~ilcframe.hand.signal.UniformSignal`: on [t_i, t_i+1], with f = (t - t_i)/dt, a cubic
u(t) = sum_{r=0..3} f^r p_r(i), whose coefficients are linear in u(i-1 .. i+2) (Hermite with finite-difference
slopes): p_r(i) = sum_j W[i, r, j] u(j). W is read off UniformSignal itself (probing it with sparse unit tables).
Over one interval the exact sampled loop is then

    x(i+1) = Phi_i x(i) + sum_j B_ij u(j),     B_ij = sum_r W[i, r, j] Gamma_ir,   j = i-1 .. i+2
    Phi_i = Phi(t_i+1, t_i),   Gamma_ir = int_{t_i}^{t_i+1} Phi(t_i+1, s) B(q(s)) f(s)^r ds

with Phi the transition matrix of A(t). Phi_i and Gamma_ir solve Z' = A(t) Z + [0 | B f^0 | .. | B f^3],
Z(t_i) = [I | 0], integrated for all intervals at once by classical Runge-Kutta with ``substeps`` steps per
interval (enough that h |lambda_max(A)| <= 0.05, and aligned with the reference grid, so that A(t) and q(t) are
smooth within each step).

Lifted model. Signals stacked time-first (row i m + c is channel c at sample i), rows q(1 .. N-1), columns
u(0 .. N-2) (shift 1: the recorded error e(1 .. N-1) against the feedforward that shapes it):

    G[block i, block j] = C (Phi_i .. Phi_l+1) B_lj summed over the intervals l <= i whose inputs include u(j)

i.e. the response of q(i+1) to u(j). The cubic reads one sample ahead on each side, so u(j) already moves q(j-1)
and q(j) slightly: G has two block superdiagonals (so the causal form x(t+1) = A_t x(t) + B_t u(t) of
:func:`ilcframe.learning.linearised.lifted_ltv` does not describe it; :func:`fill_lifted` builds it). u(N-1)
reaches q only in the last two intervals and is not a column (the laws move it with u(N-2)). The fingers are
independent, so G is zero between two fingers' channels.

Memory: G is dense, ((N-1) m)^2 floats: the index (m = 3) at the default 20 s / 10 ms is 6000 x 6000, 288 MB;
all five fingers (m = 14) would be 28000 x 28000, 6.3 GB, which :data:`MAX_LIFTED_BYTES` refuses (name fewer
fingers, ``hand.active``, or a longer ``hand.dt``).

The inertia-weighted PD-type law (``pd_type_inertia``)
------------------------------------------------------
    u_{k+1}(t) = Q[ u_k(t) + L(t) ( kLP e_k(t+1) + kLD (e_k(t+1) - e_k(t)) ) ],     u_1 = 0

with e_k(N) := e_k(N-1), Q an optional zero-phase Butterworth low-pass (``q_filter_cutoff_hz``, null: none;
``q_filter_order``) and L(t) (``gain_matrix``): ``inertia``, L(t) = M(q_d(t)) of the model along the reference
(block-diagonal over fingers; kLP, kLD in 1/s^2), which the plant declares as ``HandPlantModel.inertia``; or
``identity``, L = I (SPEC eq. 7 literally; kLP, kLD in N m/rad).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, filtfilt

from ilcframe.errors import ConfigError
from ilcframe.experiment import Memory, check
from ilcframe.hand.lq import LQSolution
from ilcframe.hand.pid import PIDGains
from ilcframe.hand.planar_chain import PlanarChain
from ilcframe.hand.runs import LQController, PIDController
from ilcframe.hand.signal import UniformSignal
from ilcframe.learning.registry import LawSpec, PlantModel
from ilcframe.signals import TrialRecord

#: the largest dense lifted model built (bytes): beyond it the learners' factorisations would not fit either
MAX_LIFTED_BYTES = 2 * 1024**3

#: target of h |lambda_max(A)| per Runge-Kutta step (local error ~ 0.05^5 / 120 ~ 3e-9 relative)
_STEP_RADIUS = 0.05


# ----- the believed loop ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BelievedLoop:
    """One finger's believed closed loop xdot = A(t) x + B(q) u: ``closed_loop(times) -> A (K, nx, nx)`` and the
    model chain for M(q) in B(q) = [0; M(q)^-1; 0]; the state is [q; qd] (LQ) or [q; qd; a] (PID), y = q."""

    chain: PlanarChain
    n_state: int
    closed_loop: Callable[[np.ndarray], np.ndarray]
    radius: float  # max |eigenvalue| of A(t), 1/s

    @property
    def n_joints(self) -> int:
        return self.chain.n


def lq_loop(chain: PlanarChain, solution: LQSolution) -> BelievedLoop:
    """The feedback-linearised LQ loop: A(t) = [[0, I], [-K(t)]], K read from the solution's table as the law
    reads it (:class:`~ilcframe.hand.signal.UniformSignal` on the solution grid)."""
    n = chain.n
    gains = UniformSignal(solution.t[0], solution.t[1] - solution.t[0], solution.K)

    def closed_loop(times: np.ndarray) -> np.ndarray:
        a = np.zeros((times.size, 2 * n, 2 * n))
        a[:, :n, n:] = np.eye(n)
        a[:, n:, :] = -gains.sample(times)
        return a

    radius = float(np.max(np.abs(np.linalg.eigvals(closed_loop(solution.t)))))
    return BelievedLoop(chain, 2 * n, closed_loop, radius)


def believed_loop(controller: LQController | PIDController) -> BelievedLoop:
    """The loop a finger's controller (:mod:`ilcframe.hand.runs`) believes in, on its own model chain."""
    if isinstance(controller, LQController):
        return lq_loop(controller.model, controller.solution)
    if isinstance(controller, PIDController):
        return pid_loop(controller.model, controller.gains)
    raise TypeError(f"no believed loop for a {type(controller).__name__}")


def pid_loop(chain: PlanarChain, gains: PIDGains) -> BelievedLoop:
    """The computed-torque PID loop: A = [[0, I, 0], [-K_P, -K_D, K_I], [-I, 0, 0]] (constant)."""
    n = chain.n
    eye = np.eye(n)
    a = np.block([[np.zeros((n, n)), eye, np.zeros((n, n))],
                  [-np.diag(gains.kp), -np.diag(gains.kd), np.diag(gains.ki)],
                  [-eye, np.zeros((n, n)), np.zeros((n, n))]])
    radius = float(np.max(np.abs(np.linalg.eigvals(a))))
    return BelievedLoop(chain, 3 * n, lambda times: np.broadcast_to(a, (times.size, 3 * n, 3 * n)), radius)


# ----- sampling -------------------------------------------------------------------------------------------------
#: the period of the probing tables: above the 4 samples any interval of the cubic reads
_PROBE_PERIOD = 5


def interpolation_weights(n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """How :class:`UniformSignal` reads a table of ``n_samples``: (W (N-1, 4, w), first (N-1,)) with
    u(t_i + f dt) = sum_r f^r sum_a W[i, r, a] u(first[i] + a), w = min(4, N) consecutive samples per interval.

    Read off UniformSignal itself: tables with a one at every 5th sample (a different phase each) are sampled at
    four points of every interval and the cubic's coefficients solved for; each interval's window of w <= 4
    samples holds at most one of a table's ones, so its coefficient is that sample's weight."""
    n = n_samples
    w = min(4, n)
    probes = (np.arange(n)[:, None] % _PROBE_PERIOD == np.arange(_PROBE_PERIOD)[None, :]).astype(float)
    signal = UniformSignal(0.0, 1.0, probes)
    nodes = np.array([0.0, 0.25, 0.5, 0.75])
    values = np.stack([signal.sample(np.arange(n - 1) + f) for f in nodes], axis=1)  # (N-1, 4 nodes, period)
    coeffs = np.einsum("rs,isp->irp", np.linalg.inv(np.vander(nodes, 4, increasing=True)), values)
    first = np.clip(np.arange(n - 1) - 1, 0, n - w)
    window = first[:, None] + np.arange(w)[None, :]  # (N-1, w) sample indices
    W = np.take_along_axis(coeffs, np.broadcast_to((window % _PROBE_PERIOD)[:, None, :], (n - 1, 4, w)), axis=2)
    return W, first


def substeps_for(loop: BelievedLoop, dt: float, reference_dt: float | None = None) -> int:
    """Runge-Kutta steps per interval: h |lambda_max| <= 0.05, a multiple of dt / reference_dt where that is an
    integer (the steps then end on the reference grid's samples, where the tables' cubics join)."""
    steps = max(2, math.ceil(loop.radius * dt / _STEP_RADIUS))
    if reference_dt:
        ratio = dt / reference_dt
        if abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1:
            r = round(ratio)
            steps = r * math.ceil(steps / r)
    return steps


def interval_maps(loop: BelievedLoop, t: np.ndarray, q_path: Callable[[np.ndarray], np.ndarray],
                  substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """(Phi (N-1, nx, nx), Gamma (N-1, 4, nx, n)) of every interval [t_i, t_i+1] of the uniform grid t (N,), the
    input matrix taken along ``q_path(times (K,)) -> q (K, n)`` (module docstring)."""
    t = np.asarray(t, float)
    dt = float(t[1] - t[0])
    starts = t[:-1]
    nx, n = loop.n_state, loop.n_joints
    h = dt / substeps

    def forcing(tau: float) -> tuple[np.ndarray, np.ndarray]:
        times = starts + tau
        return loop.closed_loop(times), np.linalg.inv(loop.chain.mass_matrix(q_path(times)))

    powers = np.arange(4)

    def rhs(tau: float, z: np.ndarray, a: np.ndarray, minv: np.ndarray) -> np.ndarray:
        dz = a @ z
        f = tau / dt
        # the forcing B f^r enters the qd rows of the four Gamma blocks
        dz[:, n : 2 * n, nx:] += (minv[:, :, None, :] * (f ** powers)[None, None, :, None]).reshape(-1, n, 4 * n)
        return dz

    z = np.zeros((starts.size, nx, nx + 4 * n))
    z[:, :, :nx] = np.eye(nx)
    at_start = forcing(0.0)
    for s in range(substeps):
        tau = s * h
        mid, end = forcing(tau + 0.5 * h), forcing(tau + h)
        k1 = rhs(tau, z, *at_start)
        k2 = rhs(tau + 0.5 * h, z + 0.5 * h * k1, *mid)
        k3 = rhs(tau + 0.5 * h, z + 0.5 * h * k2, *mid)
        k4 = rhs(tau + h, z + h * k3, *end)
        z = z + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        at_start = end
    phi = z[:, :, :nx]
    gamma = z[:, :, nx:].reshape(starts.size, nx, 4, n).transpose(0, 2, 1, 3)
    return phi, gamma


def fill_lifted(G: np.ndarray, loop: BelievedLoop, cols: slice, n_channels: int, phi: np.ndarray,
                gamma: np.ndarray, weights: tuple[np.ndarray, np.ndarray]) -> None:
    """Write one finger's part of the lifted model into G ((N-1) m, (N-1) m): rows q(1 .. N-1), columns
    u(0 .. N-2) of that finger's channels ``cols`` (of m = ``n_channels``)."""
    W, first = weights
    nb = phi.shape[0]  # N - 1 intervals = row blocks = column blocks
    nx, n = loop.n_state, loop.n_joints
    inputs = np.einsum("ira,irxc->iaxc", W, gamma)  # B_ij (N-1, w, nx, n) for j = first[i] + a
    if not G.flags.c_contiguous:
        raise ValueError("fill_lifted writes through a reshaped view: G must be C-contiguous")
    G4 = G.reshape(nb, n_channels, nb, n_channels)
    X = np.zeros((nx, nb * n))  # the state's response to u(0 .. N-2), column j n + c: channel c of u(j)
    for i in range(nb):
        hi = min(i + 3, nb)  # u(j) for j <= i + 2 has reached x(i + 1)
        X[:, : hi * n] = phi[i] @ X[:, : hi * n]
        for a in range(W.shape[2]):
            j = first[i] + a
            if j < nb:
                X[:, j * n : (j + 1) * n] += inputs[i, a]
        G4[i, cols, :hi, cols] = X[:n, : hi * n].reshape(n, hi, n)


def check_lifted_size(n_samples: int, n_inputs: int, shift: int = 1) -> None:
    """ConfigError naming ``learner.name`` when the dense lifted model would exceed :data:`MAX_LIFTED_BYTES`."""
    side = (n_samples - shift) * n_inputs
    size = 8.0 * side * side
    if size > MAX_LIFTED_BYTES:
        raise ConfigError("learner.name", f"this law needs the lifted model of the hand's loop, {side} x {side} "
                          f"({size / 1024**3:.1f} GiB) for N = {n_samples} samples and m = {n_inputs} joints; at most "
                          f"{MAX_LIFTED_BYTES / 1024**3:.0f} GiB is built",
                          "fewer fingers (hand.active=[index]), a longer hand.dt or a shorter hand.tf")


# ----- the plant model with the inertia table ---------------------------------------------------------------------
@dataclass(frozen=True)
class HandPlantModel(PlantModel):
    """A :class:`~ilcframe.learning.registry.PlantModel` that also declares the model's inertia along the
    reference, M(q_d(t)) on the output grid (N, m, m), block-diagonal over fingers (an array, or a callable
    returning one): the gain matrix of ``pd_type_inertia``."""

    inertia: np.ndarray | Callable[[], np.ndarray] | None = None

    def inertia_table(self) -> np.ndarray | None:
        """M(q_d(t)) (N, m, m) as an array (computed now if given as a callable), or None."""
        if self.inertia is None:
            return None
        table = np.asarray(self.inertia() if callable(self.inertia) else self.inertia, dtype=float)
        want = (self.n_samples, self.n_inputs, self.n_inputs)
        if table.shape != want:
            raise ValueError(f"the plant's inertia table is {table.shape}, N = {self.n_samples} and m = "
                             f"{self.n_inputs} need {want}")
        return table


# ----- the law ----------------------------------------------------------------------------------------------------
GAIN_MATRICES = ("inertia", "identity")


@dataclass(frozen=True)
class PDTypeInertiaConfig:
    """``learner.name=pd_type_inertia``: PD-type ILC gains, their gain matrix L(t) and the optional Q-filter."""

    name: str = "pd_type_inertia"
    gain_matrix: str = "inertia"  # inertia: L = M(q_d(t)) (kLP, kLD in 1/s^2) | identity: L = I (N m/rad)
    kLP: float = 400.0
    kLD: float = 2000.0
    q_filter_cutoff_hz: float | None = None  # zero-phase Butterworth low-pass; null: none
    q_filter_order: int = 2

    def __post_init__(self) -> None:
        check(self.name == "pd_type_inertia", "name",
              f"a pd_type_inertia config must be named 'pd_type_inertia', got {self.name!r}")
        check(self.gain_matrix in GAIN_MATRICES, "gain_matrix", repr(self.gain_matrix), ", ".join(GAIN_MATRICES))
        check(self.kLP >= 0, "kLP", f"must be >= 0, got {self.kLP}")
        check(self.kLD >= 0, "kLD", f"must be >= 0, got {self.kLD}")
        check(self.q_filter_cutoff_hz is None or self.q_filter_cutoff_hz > 0, "q_filter_cutoff_hz", "must be > 0")
        check(1 <= self.q_filter_order <= 8, "q_filter_order", f"got {self.q_filter_order}", "1..8")


def pd_type_update(u: np.ndarray, e: np.ndarray, kLP: float, kLD: float, gain: np.ndarray | None = None) -> np.ndarray:
    """u_{k+1}(t) = u_k(t) + L(t) [kLP e(t+1) + kLD (e(t+1) - e(t))]; u, e (N, m), gain L (N, m, m) or None (I).

    e(N) := e(N-1) at the last sample.
    """
    e_next = np.concatenate([e[1:], e[-1:]], axis=0)
    step = kLP * e_next + kLD * (e_next - e)
    if gain is not None:
        step = np.einsum("tij,tj->ti", gain, step)
    return u + step


class InertiaPDLearner:
    """PD-type ILC on the (N, m) table ``memory[key]``; ``update`` is a pure function of its arguments.

    gain: the (N, m, m) gain matrix L(t), or None for L = I.
    """

    def __init__(self, cfg: PDTypeInertiaConfig, shape: tuple[int, int], dt: float, gain: np.ndarray | None,
                 key: str = "feedforward", error_signal: str = "error"):
        self.cfg = cfg
        self.shape = shape
        self.gain = gain
        self.key, self.error_signal = key, error_signal
        self._filter = None
        if cfg.q_filter_cutoff_hz is not None:
            nyq = 0.5 / dt
            if cfg.q_filter_cutoff_hz >= nyq:
                raise ConfigError("q_filter_cutoff_hz",
                                  f"{cfg.q_filter_cutoff_hz} Hz is not below Nyquist ({nyq:g} Hz)")
            self._filter = butter(cfg.q_filter_order, cfg.q_filter_cutoff_hz / nyq)

    def initial(self) -> Memory:
        return {self.key: np.zeros(self.shape)}

    def update(self, memory: Memory, record: TrialRecord, k: int) -> Memory:
        u = np.asarray(memory[self.key], float)
        e = np.asarray(record.signals[self.error_signal], float)
        if u.shape != self.shape or e.shape != self.shape:
            raise ValueError(f"pd_type_inertia: {self.key} {u.shape} / {self.error_signal} {e.shape} must both be "
                             f"{self.shape}")
        nxt = pd_type_update(u, e, self.cfg.kLP, self.cfg.kLD, self.gain)
        if self._filter is not None:
            nxt = filtfilt(*self._filter, nxt, axis=0)
        return {**memory, self.key: nxt}


def build_pd_type_inertia(cfg: PDTypeInertiaConfig, plant: PlantModel) -> InertiaPDLearner:
    """The law on ``plant``; ``gain_matrix: inertia`` takes L(t) from the plant's ``inertia`` (a
    :class:`HandPlantModel`), and is refused naming ``gain_matrix`` for a plant that declares none."""
    gain = None
    if cfg.gain_matrix == "inertia":
        table = plant.inertia_table() if isinstance(plant, HandPlantModel) else None
        if table is None:
            raise ConfigError("gain_matrix", "'inertia' needs the model's inertia matrices along the reference, "
                              "which this experiment does not declare", "identity")
        gain = table
    return InertiaPDLearner(cfg, plant.shape, plant.dt, gain, plant.memory_key, plant.error_signal)


PD_TYPE_INERTIA = LawSpec("pd_type_inertia", PDTypeInertiaConfig, build_pd_type_inertia,
                          description="PD-type ILC weighted by the model's inertia along the reference (hand)")
