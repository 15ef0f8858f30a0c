"""Shape checks between time-first records and lifted matrices, shared by the lifted ILC laws.

A lifted matrix G (n p, n m) maps u (n, m) to e (n, p), both stacked time-first (row-major flattening, as in
``ilcframe.learning.lifted``). The record's error must already be aligned with G's rows: for the r-shifted model
of a relative-degree-r plant that is e(r .. n-1+r), i.e. ``e_record[r:]`` with ``u_record[:n]``, n = N - r.
"""

from __future__ import annotations

import numpy as np

from ilcframe.learning._validate import LearningInputError, as_signal, check_array_finite, restore


def as_lifted_matrix(M: object, name: str) -> np.ndarray:
    """``M`` as a finite, nonempty float matrix."""
    arr = np.asarray(M, dtype=float)
    if arr.ndim != 2 or arr.size == 0:
        raise LearningInputError(f"{name} must be a nonempty lifted matrix (2-D), got shape {arr.shape}")
    check_array_finite(arr, name)
    return arr


def lifted_record(u_k: object, e_k: object, G: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, bool]:
    """(u (n m,), e (n p,), m, u_was_1d) from u_k (n,) | (n, m), e_k (n,) | (n, p), checked against G (n p, n m)."""
    u, u_1d = as_signal(u_k, "u_k")
    e, _ = as_signal(e_k, "e_k")
    n, m = u.shape
    p = e.shape[1]
    if e.shape[0] != n:
        raise LearningInputError(f"u_k has {n} samples but e_k has {e.shape[0]}; they must match")
    if G.shape != (n * p, n * m):
        raise LearningInputError(
            f"G is {G.shape}, but u_k {u.shape} and e_k {e.shape} need G of shape {(n * p, n * m)} "
            "(time-first lifted, rows aligned with e_k: pass e_record[r:] for an r-shifted model)"
        )
    return u.reshape(-1), e.reshape(-1), m, u_1d


def to_record(v: np.ndarray, m: int, was_1d: bool) -> np.ndarray:
    """Lifted (n m,) -> (n, m), or (n,) when the input came in 1-D."""
    return restore(v.reshape(-1, m), was_1d)


def on_window(window_law, u_k: object, e_k: object, shift: int, tail: str = "continue") -> np.ndarray:
    """Apply a law on G's window to whole trial records: u_k (N, m), e_k (N, p) -> u_{k+1} (N, m).

    The lifted model of a relative-degree-``shift`` plant sees u(0 .. N-1-shift) and e(shift .. N-1), so
    ``window_law(u_k[:n], e_k[shift:])`` (n = N - shift) gives u_{k+1} there. The last ``shift`` inputs reach no
    sample of the trial: ``tail="continue"`` keeps their value plus the window's last change (the input stays
    continuous), ``tail="hold"`` sets them to the window's last value (which keeps them inside any bound the
    window's inputs obey).
    """
    u, u_1d = as_signal(u_k, "u_k")
    e, _ = as_signal(e_k, "e_k")
    if e.shape[0] != u.shape[0]:
        raise LearningInputError(f"u_k has {u.shape[0]} samples but e_k has {e.shape[0]}; they must match")
    n = u.shape[0] - shift
    if n < 1:
        raise LearningInputError(f"a trial of {u.shape[0]} samples is too short for shift {shift}")
    window = np.asarray(window_law(u[:n], e[shift:]), dtype=float).reshape(n, -1)
    u_next = u.copy()
    u_next[:n] = window
    if tail == "hold":
        u_next[n:] = window[-1]
    elif tail == "continue":
        u_next[n:] += window[-1] - u[n - 1]
    else:
        raise ValueError(f"tail must be 'continue' or 'hold', got {tail!r}")
    return restore(u_next, u_1d)
