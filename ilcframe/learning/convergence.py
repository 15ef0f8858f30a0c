"""Convergence analysis of linear ILC on a lifted plant (SPEC §1, Section IV; the paper only tests it).

Lifted plant e_k = r - G u_k - (free response), G (N p x N m) from ``ilcframe.learning.lifted``. A linear law
with learning matrix L (N m x N p) and optional Q-filter (N m x N m),

    u_{k+1} = Q ( u_k + L e_k ),

gives u_{k+1} - u_inf = Q (I - L G) (u_k - u_inf). Hence (standard lifted-ILC results):

- asymptotic convergence for every initial input  <=>  rho( Q (I - L G) ) < 1;
- monotonic convergence of ||u_k - u_inf||_2       <=   || Q (I - L G) ||_2 < 1;
- in the error domain (G square and invertible) e_{k+1} - e_inf = G Q (I - L G) G^-1 (e_k - e_inf); without Q
  this is (I - G L), and || I - G L ||_2 < 1 makes ||e_k||_2 fall monotonically.

A law that filters only the step (u_{k+1} = u_k + Q L e_k, as the gradient law of eq. 9 does) is analysed by
passing L' = Q L and Q = None.

The shift matters. A relative-degree-one plant (D = 0) on the unshifted lifted model
(``relative_degree_shift=0``) has a strictly lower triangular G; pairing it with L = K_P I (a law without the
one-step shift) makes I - L G unit lower triangular: rho = 1 whatever the gain, no convergence. The laws of
eq. 7 read e(t+1), and on the shifted model (``relative_degree_shift=1``, u(0..N-1) -> e(1..N)) their learning
matrices are (``shift=1``, the default here)

    P-type    L = I_N (x) K_P                                 rho(I - L G) = rho(I - K_P C B)
    PD-type   L = I_N (x) (K_P + K_D) - S_sub (x) K_D         rho(I - L G) = rho(I - (K_P + K_D) C B)

(S_sub: ones on the first subdiagonal; the PD term at t = 0 also reads e(0), which is the same on every trial
when the trial starts from the same state and therefore does not enter the convergence condition; it is left
out.) A record of N samples e(0..N-1) fits this with N - 1 samples: u(0..N-2) -> e(1..N-1); u(N-1) reaches no
recorded error. ``shift=0`` instead gives the exact N x N matrix that ``laws.p_type`` / ``laws.pd_type`` apply
to a record e(0..N-1), padding included (u_{k+1} = u_k + L e_k holds to rounding), for use with the unshifted
model.

Spectral radius of non-normal matrices: I - L G is block lower triangular, whose eigenvalues a dense solver
returns with errors of order eps^(1/N) (0.65 instead of 0.5 for a 2 x 2 plant over 60 samples). When the
iteration matrix is block lower triangular the eigenvalues are taken from its diagonal blocks instead (exact);
otherwise (e.g. with a dense Q) a dense eigensolver is used and the report says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcframe.learning._validate import LearningInputError, gain_matrix
from ilcframe.learning.laws import PADS


@dataclass(frozen=True)
class ConvergenceReport:
    """Numbers and verdicts of one analysis.

    spectral_radius: rho(Q(I - LG)); norm_2: ||Q(I - LG)||_2; error_norm_2: ||G Q (I - LG) G^-1||_2 (None when
    G is not square or is singular); verdicts converges (rho < 1), monotonic (norm_2 < 1, input domain),
    error_monotonic (error_norm_2 < 1); eig_method: "block-triangular(b)" (exact) or "dense".
    """

    spectral_radius: float
    norm_2: float
    error_norm_2: float | None
    converges: bool
    monotonic: bool
    error_monotonic: bool | None
    eig_method: str


def _block_lower_triangular_size(M: np.ndarray) -> int | None:
    """Smallest block size b (dividing n, b <= n/2) for which M is block lower triangular; None if none."""
    n = M.shape[0]
    atol = 1e-13 * max(1.0, float(np.abs(M).max()))
    for b in range(1, n // 2 + 1):
        if n % b:
            continue
        upper_ok = True
        for i in range(n // b - 1):
            if np.abs(M[i * b : (i + 1) * b, (i + 1) * b :]).max() > atol:
                upper_ok = False
                break
        if upper_ok:
            return b
    return None


def spectral_radius(M: np.ndarray) -> tuple[float, str]:
    """rho(M) and the method: diagonal blocks when M is block lower triangular, else a dense eigensolver."""
    M = np.asarray(M, dtype=float)
    if M.ndim != 2 or M.shape[0] != M.shape[1]:
        raise LearningInputError(f"spectral radius needs a square matrix, got shape {M.shape}")
    b = _block_lower_triangular_size(M)
    if b is None:
        return float(np.abs(np.linalg.eigvals(M)).max()), "dense"
    rho = max(
        float(np.abs(np.linalg.eigvals(M[i * b : (i + 1) * b, i * b : (i + 1) * b])).max())
        for i in range(M.shape[0] // b)
    )
    return rho, f"block-triangular({b})"


def analyze_convergence(G: np.ndarray, L: np.ndarray, Q: np.ndarray | None = None) -> ConvergenceReport:
    """Convergence numbers and verdicts of u_{k+1} = Q(u_k + L e_k) on the lifted plant G.

    G: (N p, N m); L: (N m, N p); Q: (N m, N m) or None (identity).
    """
    G = np.asarray(G, dtype=float)
    L = np.asarray(L, dtype=float)
    if G.ndim != 2 or L.ndim != 2 or L.shape != (G.shape[1], G.shape[0]):
        raise LearningInputError(
            f"learning matrix L must be the transpose shape of G: G is {G.shape}, so L must be "
            f"{(G.shape[1], G.shape[0])}, got {L.shape}"
        )
    n_u = G.shape[1]
    M = np.eye(n_u) - L @ G
    if Q is not None:
        Q = np.asarray(Q, dtype=float)
        if Q.shape != (n_u, n_u):
            raise LearningInputError(f"Q must be ({n_u}, {n_u}) (acting on the lifted input), got {Q.shape}")
        M = Q @ M
    rho, method = spectral_radius(M)
    norm = float(np.linalg.norm(M, 2))
    err_norm = None
    if G.shape[0] == G.shape[1]:
        if Q is None:
            err_norm = float(np.linalg.norm(np.eye(n_u) - G @ L, 2))
        elif np.linalg.cond(G) < 1e12:
            # G M G^-1 = (G^-T (G M)^T)^T
            err_norm = float(np.linalg.norm(np.linalg.solve(G.T, (G @ M).T).T, 2))
    return ConvergenceReport(
        spectral_radius=rho,
        norm_2=norm,
        error_norm_2=err_norm,
        converges=rho < 1.0,
        monotonic=norm < 1.0,
        error_monotonic=None if err_norm is None else err_norm < 1.0,
        eig_method=method,
    )


def _shift_matrix(n: int, shift: int, pad: str) -> np.ndarray:
    if shift == 1:
        return np.eye(n)
    if shift == 0:
        if pad not in PADS:
            raise LearningInputError(f"pad '{pad}' is unknown; allowed: {sorted(PADS)}")
        s = np.eye(n, k=1)
        if pad == "hold":
            s[n - 1, n - 1] = 1.0
        return s
    raise LearningInputError(f"shift must be 1 (shifted lifted model) or 0 (record frame), got {shift}")


def pd_type_learning_matrix(
    n_samples: int, kLP: object, kLD: object, n_channels: int = 1, shift: int = 1, pad: str = "hold"
) -> np.ndarray:
    """Learning matrix L (N m, N m) of the PD-type law of eq. 7 (module docstring for ``shift``; ``pad`` only
    matters for shift = 0). Gains as in ``laws.pd_type``."""
    if n_samples < 1:
        raise LearningInputError(f"n_samples must be >= 1, got {n_samples}")
    kp = gain_matrix(kLP, n_channels, "kLP")
    kd = gain_matrix(kLD, n_channels, "kLD")
    ahead = _shift_matrix(n_samples, shift, pad)  # picks e(t+1) from the error vector
    now = np.eye(n_samples) if shift == 0 else np.eye(n_samples, k=-1)  # picks e(t)
    return np.kron(ahead, kp + kd) - np.kron(now, kd)


def p_type_learning_matrix(
    n_samples: int, kLP: object, n_channels: int = 1, shift: int = 1, pad: str = "hold"
) -> np.ndarray:
    """Learning matrix L (N m, N m) of the P-type law u_{k+1}(t) = u_k(t) + K_P e_k(t+1)."""
    return pd_type_learning_matrix(n_samples, kLP, 0.0, n_channels=n_channels, shift=shift, pad=pad)
