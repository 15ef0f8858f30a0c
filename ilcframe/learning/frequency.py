"""Frequency-domain convergence and robustness check of linear ILC, u_{k+1} = Q (u_k + L e_k).

Plant G(z) (p x m), learning filter L(z) (m x p, may be non-causal, e.g. a lead z^r), Q-filter Q(z) (m x m), all
evaluated on the unit circle z = e^{jw}, w in [0, pi] rad/sample (w = 2 pi f / f_s). The trial-to-trial map of
the input (and, for Q = I, of the error) at frequency w is Q (I - L G), and the check is

    c(w) = sigma_max( Q(e^jw) (I - L(e^jw) G(e^jw)) ),      margin = 1 - max_w c(w).

margin > 0 (max c < 1): monotone convergence in the frequency-domain sense. For causal L G (e.g. a P-type law
L = kp z on a relative-degree-one plant) and Q = I, the lifted iteration matrix I - G L over any n samples is a
finite section of the Toeplitz operator of I - G L, so ||I - G L||_2 <= max_w c(w): the error 2-norm falls every
trial for every trial length. margin < 0: some frequency band is amplified every trial; for long trials the
lifted norm approaches max c, and the error grows over trials (a transient that, for a plant with CB != 0 and
|1 - kp CB| < 1, still ends in convergence after very many trials, but long after it has blown up). With a
non-causal Q (zero-phase filtering of a finite record) the link to the lifted matrix holds only approximately,
away from the record's edges.

Frequency responses: from a transfer function (``freqresp_tf``, scipy.signal.dfreqresp), a state-space model
(``freqresp_ss``, C (zI - A)^-1 B + D) or Markov parameters by FFT (``freqresp_markov``: the impulse response,
e.g. the first block column of a lifted G, zero-padded). Arrays are frequency-first: (W,) for SISO or
(W, rows, cols).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from scipy import signal

from ilcframe.learning._validate import LearningInputError, check_array_finite
from ilcframe.learning.lifted import _check_ss


def frequency_grid(n_points: int = 1024) -> np.ndarray:
    """w (n_points,) evenly spaced on [0, pi] rad/sample."""
    if n_points < 2:
        raise LearningInputError(f"frequency grid needs n_points >= 2, got {n_points}")
    return np.linspace(0.0, np.pi, int(n_points))


def freqresp_tf(num: object, den: object, w: np.ndarray) -> np.ndarray:
    """H(e^jw) (W,) of the SISO discrete H(z) = num(z)/den(z) (descending powers of z), sample time 1."""
    _, h = signal.dfreqresp(signal.dlti(num, den, dt=1), w=np.asarray(w, dtype=float))
    return np.asarray(h, dtype=complex)


def freqresp_ss(A, B, C, D, w: np.ndarray) -> np.ndarray:
    """G(e^jw) = C (e^jw I - A)^-1 B + D, (W, p, m); D may be None (zero)."""
    A, B, C, D = _check_ss(A, B, C, D)
    z = np.exp(1j * np.asarray(w, dtype=float))
    M = z[:, None, None] * np.eye(A.shape[0]) - A  # (W, n, n)
    return C @ np.linalg.solve(M, np.broadcast_to(B, (z.size, *B.shape)).astype(complex)) + D


def freqresp_markov(markov: np.ndarray, n_fft: int) -> tuple[np.ndarray, np.ndarray]:
    """(w, H): H(e^jw) = sum_i h_i e^{-j w i} on w = 2 pi k / n_fft, k = 0 .. n_fft//2, from h (K, p, m) or (K,).

    An FIR truncation of the impulse response: exact for an FIR plant, and for a stable IIR plant up to the tail
    of h beyond K. n_fft >= K.
    """
    h = np.asarray(markov, dtype=float)
    if h.ndim not in (1, 3) or h.shape[0] == 0:
        raise LearningInputError(f"markov must be (K,) or (K, p, m), got shape {h.shape}")
    if n_fft < h.shape[0]:
        raise LearningInputError(f"n_fft = {n_fft} is shorter than the {h.shape[0]} Markov parameters")
    H = np.fft.rfft(h, n=int(n_fft), axis=0)
    return 2 * np.pi * np.arange(H.shape[0]) / n_fft, H


def _as_stack(x: object, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=complex)
    if arr.ndim == 1:
        arr = arr[:, None, None]
    if arr.ndim != 3:
        raise LearningInputError(f"{name} must be (W,) or (W, rows, cols), got shape {np.shape(x)}")
    check_array_finite(np.abs(arr), name)
    return arr


def convergence_curve(G_w: object, L_w: object, Q_w: object | None = None) -> np.ndarray:
    """c(w) = sigma_max(Q (I - L G)) (W,): G_w (W,) | (W, p, m), L_w (W,) | (W, m, p), Q_w None | (W,) | (W, m, m)."""
    G = _as_stack(G_w, "G_w")
    L = _as_stack(L_w, "L_w")
    n_w, p, m = G.shape
    if L.shape != (n_w, m, p):
        raise LearningInputError(f"L_w must be {(n_w, m, p)} for G_w {G.shape}, got {L.shape}")
    M = np.eye(m) - L @ G
    if Q_w is not None:
        Q = _as_stack(Q_w, "Q_w")
        if Q.shape[1:] == (1, 1) and m > 1:
            Q = Q * np.eye(m)
        if Q.shape != (n_w, m, m):
            raise LearningInputError(f"Q_w must be (W,) or {(n_w, m, m)}, got {np.shape(Q_w)}")
        M = Q @ M
    return np.linalg.svd(M, compute_uv=False)[:, 0]


def monotone_margin(curve: np.ndarray) -> float:
    """1 - max_w c(w): positive predicts monotone convergence, negative an amplified band."""
    c = np.asarray(curve, dtype=float)
    if c.size == 0:
        raise LearningInputError("empty convergence curve")
    return 1.0 - float(c.max())


def plot_convergence_curve(w: np.ndarray, curve: np.ndarray, fs_hz: float | None = None,
                           label: str = "sigma_max(Q (I - L G))") -> Figure:
    """A Figure of c(w) over frequency (Hz when fs_hz is given, else rad/sample) with the unit line."""
    w = np.asarray(w, dtype=float)
    c = np.asarray(curve, dtype=float)
    if w.shape != c.shape:
        raise LearningInputError(f"w {w.shape} and curve {c.shape} must have the same shape")
    x = w * fs_hz / (2 * np.pi) if fs_hz else w
    fig = Figure(figsize=(6, 3.5))
    ax = fig.add_subplot()
    ax.plot(x, c, label=label)
    ax.axhline(1.0, color="k", linestyle="--", linewidth=1, label="1 (monotone bound)")
    ax.set_xlabel("frequency [Hz]" if fs_hz else "frequency [rad/sample]")
    ax.set_ylabel("|.|")
    ax.set_title(f"ILC convergence check, margin {monotone_margin(c):+.3g}")
    ax.legend()
    ax.grid(True, alpha=0.3)
    return fig
