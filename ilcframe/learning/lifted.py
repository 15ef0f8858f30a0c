"""Lifted (trial-domain) description of a discrete LTI plant, for ILC analysis and norm-optimal ILC.

Plant, one trial of N samples from the same initial state x(0):

    x(t+1) = A x(t) + B u(t),   y(t) = C x(t) + D u(t),      u (m inputs), y (p outputs)

Markov parameters h_0 = D, h_i = C A^{i-1} B (i >= 1), so y(t) = C A^t x(0) + sum_{j <= t} h_{t-j} u(j).

Lifted vectors stack the samples time-first, each with its channels (the row-major flattening of an (N, m)
array): u = (u(0)_1 .. u(0)_m, u(1)_1, ..., u(N-1)_m). The lifted matrix G (N p x N m) is block
lower-triangular Toeplitz:

    y = G u + (free response),   G[i, j] = h_{i - j + r}  for i - j + r >= 0, else 0,   blocks (p x m)

with the relative-degree shift r (``relative_degree_shift``): row block i holds y(i + r), so the map is u(0 ..
N-1) -> y(r .. N-1+r). For a plant with D = 0 (relative degree one), r = 0 gives a strictly lower triangular,
singular G (u(t) never reaches y(t)); r = 1 gives G with C B on the diagonal, invertible when C B is. A shift
r is only valid if h_0 .. h_{r-1} vanish (else y(i + r) would depend on inputs beyond the lifted window):
refused otherwise.
"""

from __future__ import annotations

import numpy as np

from ilcframe.learning._validate import LearningInputError


def _as_matrix(x: object, name: str) -> np.ndarray:
    arr = np.atleast_2d(np.asarray(x, dtype=float))
    if arr.ndim != 2:
        raise LearningInputError(f"{name} must be a matrix, got shape {arr.shape}")
    return arr


def _check_ss(A, B, C, D) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    A, B, C = _as_matrix(A, "A"), _as_matrix(B, "B"), _as_matrix(C, "C")
    n = A.shape[0]
    if A.shape != (n, n):
        raise LearningInputError(f"A must be square, got {A.shape}")
    if B.shape[0] != n:
        raise LearningInputError(f"B must have {n} rows (the state dimension of A), got {B.shape}")
    if C.shape[1] != n:
        raise LearningInputError(f"C must have {n} columns (the state dimension of A), got {C.shape}")
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else _as_matrix(D, "D")
    if D.shape != (C.shape[0], B.shape[1]):
        raise LearningInputError(f"D must be {(C.shape[0], B.shape[1])} (outputs x inputs), got {D.shape}")
    return A, B, C, D


def markov_parameters(A, B, C, D, count: int) -> np.ndarray:
    """h_0 .. h_{count-1} of the plant: (count, p, m), h_0 = D, h_i = C A^{i-1} B. D may be None (zero)."""
    A, B, C, D = _check_ss(A, B, C, D)
    if count < 1:
        raise LearningInputError(f"markov_parameters needs count >= 1, got {count}")
    h = np.empty((count, C.shape[0], B.shape[1]))
    h[0] = D
    ak_b = B
    for i in range(1, count):
        h[i] = C @ ak_b
        ak_b = A @ ak_b
    return h


def relative_degree(markov: np.ndarray, tol: float = 1e-12) -> int:
    """The smallest r with h_r != 0 (|h_r| > tol * max|h|); raises if all Markov parameters given vanish."""
    h = np.asarray(markov, dtype=float)
    scale = float(np.abs(h).max()) if h.size else 0.0
    for r in range(h.shape[0]):
        if np.abs(h[r]).max() > tol * scale and scale > 0:
            return r
    raise LearningInputError("all Markov parameters are zero: the plant does not respond to its input")


def lifted_from_markov(markov: np.ndarray, n_samples: int, relative_degree_shift: int = 0) -> np.ndarray:
    """Lifted G (N p, N m) from Markov parameters ``markov`` (K, p, m) (or (K,) for SISO).

    Parameters beyond the K given are taken as zero (an FIR plant of length K). ``relative_degree_shift`` r:
    row block i is y(i + r); h_0 .. h_{r-1} must be zero.
    """
    h = np.asarray(markov, dtype=float)
    if h.ndim == 1:
        h = h[:, None, None]
    if h.ndim != 3 or h.shape[0] == 0:
        raise LearningInputError(f"markov must be (K, p, m) or (K,), got shape {np.shape(markov)}")
    r = int(relative_degree_shift)
    if r < 0:
        raise LearningInputError(f"relative_degree_shift must be >= 0, got {relative_degree_shift}")
    if n_samples < 1:
        raise LearningInputError(f"lifted matrix needs n_samples >= 1, got {n_samples}")
    scale = max(float(np.abs(h).max()), 1e-300)
    for i in range(min(r, h.shape[0])):
        if np.abs(h[i]).max() > 1e-12 * scale:
            raise LearningInputError(
                f"relative_degree_shift = {r} but Markov parameter h_{i} is nonzero (max |h_{i}| = "
                f"{np.abs(h[i]).max():.3g}): the plant's relative degree is {i}; "
                f"use relative_degree_shift <= {i}"
            )
    K, p, m = h.shape
    G = np.zeros((n_samples, p, n_samples, m))
    # block (i, j) = h_{i-j+r} for i >= j; zero above the diagonal because h_0..h_{r-1} vanish
    for d in range(min(n_samples, K - r)):
        i = np.arange(d, n_samples)
        G[i, :, i - d, :] = h[d + r]
    return G.reshape(n_samples * p, n_samples * m)


def lifted_matrix(A, B, C, D, n_samples: int, relative_degree_shift: int = 0) -> np.ndarray:
    """Lifted G (N p, N m) of the LTI plant (A, B, C, D) over N samples; D may be None (zero)."""
    h = markov_parameters(A, B, C, D, n_samples + int(relative_degree_shift))
    return lifted_from_markov(h, n_samples, relative_degree_shift)


def to_lifted(x: np.ndarray) -> np.ndarray:
    """Time-first signal (N,) or (N, m) -> lifted vector (N m,), samples stacked with their channels."""
    return np.asarray(x, dtype=float).reshape(-1)


def from_lifted(v: np.ndarray, n_channels: int) -> np.ndarray:
    """Lifted vector (N m,) -> time-first (N, m)."""
    v = np.asarray(v, dtype=float)
    if v.ndim != 1 or v.size % n_channels:
        raise LearningInputError(
            f"lifted vector of shape {v.shape} does not split into {n_channels} channels"
        )
    return v.reshape(-1, n_channels)
