"""P-type and PD-type iterative learning laws with the one-step shift (SPEC §1, Section IV, eq. 7).

Trial k, discrete time t = 0 .. N-1, error e_k(t) = theta_d(t) - theta_k(t), feedforward u_k(t):

    P-type    u_{k+1}(t) = u_k(t) + K_P e_k(t+1)
    PD-type   u_{k+1}(t) = u_k(t) + K_P e_k(t+1) + K_D ( e_k(t+1) - e_k(t) )          (eq. 7)

The shift by one sample is the point of the law: with a plant of relative degree one, u_k(t) first shows up in
e_k(t+1), so the update at t must read the error one step later (see ``ilcframe.learning.convergence``).

The last sample. A record holds e_k(0 .. N-1), so e_k(N) does not exist. It is padded (``pad``):

- ``"hold"`` (default): e_k(N) := e_k(N-1). Then u_{k+1}(N-1) = u_k(N-1) + K_P e_k(N-1) (the D term is zero
  there); for the P-type law this is exactly the increment applied at N-2, so the feedforward stays continuous
  at the end.
- ``"zero"``: e_k(N) := 0. Then the P-type law leaves u(N-1) unchanged; the PD-type law adds -K_D e_k(N-1).

Either way u(N-1) only acts on e(N), which no record contains, so the choice does not change the recorded
error of a relative-degree-one plant; it only decides what the feedforward looks like at its last sample.

Gains K_P, K_D: a scalar, a per-channel vector (m,) (diagonal gain) or an (m, m) matrix, applied as K e(t) on
each sample. Negative gains (a negative scalar or entry, or a matrix whose symmetric part is not positive
semidefinite) are refused. A Q-filter, where wanted, is applied by the caller to the result (u_{k+1} = Q[u_k +
L e_k], see ``ilcframe.learning.qfilter``): the laws stay pure.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ilcframe.learning._validate import LearningInputError, as_signal, gain_matrix, restore, same_shape


def _next_hold(e: np.ndarray) -> np.ndarray:
    return np.concatenate([e[1:], e[-1:]], axis=0)


def _next_zero(e: np.ndarray) -> np.ndarray:
    return np.concatenate([e[1:], np.zeros_like(e[-1:])], axis=0)


#: pad name -> function (N, m) error -> (N, m) shifted error e(t+1), padded at t = N-1
PADS: dict[str, Callable[[np.ndarray], np.ndarray]] = {"hold": _next_hold, "zero": _next_zero}


def shift_ahead(e: np.ndarray, pad: str = "hold") -> np.ndarray:
    """e(t+1) for t = 0 .. N-1 with e(N) padded by ``pad`` ("hold" or "zero"); (N,) or (N, m) in and out."""
    if pad not in PADS:
        raise LearningInputError(f"pad '{pad}' is unknown; allowed: {sorted(PADS)}")
    arr, was_1d = as_signal(e, "e")
    return restore(PADS[pad](arr), was_1d)


def p_type(u_k: np.ndarray, e_k: np.ndarray, kLP: object, pad: str = "hold") -> np.ndarray:
    """P-type update u_{k+1}(t) = u_k(t) + K_P e_k(t+1).

    u_k, e_k: (N,) or (N, m), same shape; kLP: scalar, (m,) or (m, m), non-negative; pad: as in
    :func:`pd_type`. Returns u_{k+1}, the shape of u_k.
    """
    return pd_type(u_k, e_k, kLP, 0.0, pad=pad)


def pd_type(u_k: np.ndarray, e_k: np.ndarray, kLP: object, kLD: object, pad: str = "hold") -> np.ndarray:
    """PD-type update of SPEC eq. 7: u_{k+1}(t) = u_k(t) + K_P e_k(t+1) + K_D (e_k(t+1) - e_k(t)).

    u_k, e_k: (N,) or (N, m), same shape; kLP, kLD: scalar, (m,) or (m, m), non-negative.
    pad: how e_k(N) is filled ("hold": e_k(N-1), "zero": 0). Returns u_{k+1}, the shape of u_k.
    """
    if pad not in PADS:
        raise LearningInputError(f"pad '{pad}' is unknown; allowed: {sorted(PADS)}")
    u, u_1d = as_signal(u_k, "u_k")
    e, _ = as_signal(e_k, "e_k")
    same_shape(u, e, "u_k", "e_k")
    m = u.shape[1]
    kp = gain_matrix(kLP, m, "kLP")
    kd = gain_matrix(kLD, m, "kLD")
    e_next = PADS[pad](e)
    # time-first rows: K e(t) for every t is E @ K^T
    u_next = u + e_next @ kp.T + (e_next - e) @ kd.T
    return restore(u_next, u_1d)
