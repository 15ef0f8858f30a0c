"""Input checks shared by the ILC laws (SPEC §1, Section IV): signal shapes, gains, weights.

Signals are time-first: (N,) for one channel or (N, m) for m channels. The laws work on (N, m) internally and
hand back the shape they were given; :func:`as_signal` and :func:`restore` do that round trip.
"""

from __future__ import annotations

import numpy as np

from ilcframe.errors import IlcError


class LearningInputError(IlcError, ValueError):
    """An ILC law was given an array of the wrong shape, a negative gain, a non-finite sample, ..."""


def as_signal(x: object, name: str) -> tuple[np.ndarray, bool]:
    """``x`` as a float (N, m) array, and whether it came in as (N,). Rejects other ranks, N = 0, NaN/inf."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim not in (1, 2):
        raise LearningInputError(
            f"{name}: expected a time-first signal of shape (N,) or (N, m), got shape {arr.shape}"
        )
    if arr.shape[0] == 0:
        raise LearningInputError(f"{name}: the signal has no samples (N = 0)")
    was_1d = arr.ndim == 1
    arr2 = arr[:, None] if was_1d else arr
    check_array_finite(arr2, name)
    return arr2, was_1d


def restore(x: np.ndarray, was_1d: bool) -> np.ndarray:
    """Undo :func:`as_signal`'s reshape: (N, 1) -> (N,) when the input was 1-D."""
    return x[:, 0] if was_1d else x


def check_array_finite(arr: np.ndarray, name: str) -> None:
    """Raise naming the first (sample, channel) that is NaN or inf."""
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise LearningInputError(
            f"{name}: non-finite value {arr[idx]!r} at index {idx}; the trial record is corrupt or diverged"
        )


def same_shape(a: np.ndarray, b: np.ndarray, name_a: str, name_b: str) -> None:
    if a.shape != b.shape:
        raise LearningInputError(
            f"{name_a} has shape {a.shape} but {name_b} has shape {b.shape}; they must match"
        )


def gain_matrix(k: object, m: int, name: str, psd_tol: float = 1e-12) -> np.ndarray:
    """A learning gain as an (m, m) matrix, from a scalar, a per-channel vector (m,) or a matrix (m, m).

    "Non-negative" means: scalar >= 0; every vector entry >= 0; for a matrix, the symmetric part (K + K^T)/2
    is positive semidefinite, i.e. x^T K x >= 0 for every error direction x, so the gain never pushes the
    feedforward against the error. Raises :class:`LearningInputError` naming the gain otherwise.
    """
    arr = np.asarray(k, dtype=float)
    check_array_finite(np.atleast_1d(arr), name)
    if arr.ndim == 0:
        if arr < 0:
            raise LearningInputError(f"learning gain {name} = {float(arr)} is negative; use a gain >= 0")
        return float(arr) * np.eye(m)
    if arr.ndim == 1:
        if arr.shape != (m,):
            raise LearningInputError(
                f"learning gain {name}: a per-channel vector needs {m} entries (one per channel), "
                f"got {arr.shape}"
            )
        neg = np.flatnonzero(arr < 0)
        if neg.size:
            raise LearningInputError(
                f"learning gain {name} is negative on channel {int(neg[0])} ({arr[neg[0]]}); use gains >= 0"
            )
        return np.diag(arr)
    if arr.shape != (m, m):
        raise LearningInputError(f"learning gain {name}: a matrix gain must be ({m}, {m}), got {arr.shape}")
    lam_min = float(np.linalg.eigvalsh(0.5 * (arr + arr.T)).min())
    if lam_min < -psd_tol * max(1.0, float(np.abs(arr).max())):
        raise LearningInputError(
            f"learning gain {name}: the symmetric part of the matrix has eigenvalue {lam_min:.3g} < 0 "
            "(it pushes against the error in some direction); use a matrix with (K + K^T)/2 "
            "positive semidefinite"
        )
    return arr.copy()


def weight_matrix(w: object, n: int, name: str, definite: bool = False) -> np.ndarray:
    """A quadratic weight as an (n, n) symmetric matrix, from a scalar (w I), a diagonal (n,) or (n, n).

    Requires symmetric, and positive semidefinite (``definite=False``) or definite (``definite=True``).
    """
    arr = np.asarray(w, dtype=float)
    check_array_finite(np.atleast_1d(arr), name)
    if arr.ndim == 0:
        mat = float(arr) * np.eye(n)
    elif arr.ndim == 1:
        if arr.shape != (n,):
            raise LearningInputError(f"weight {name}: a diagonal vector needs {n} entries, got {arr.shape}")
        mat = np.diag(arr)
    elif arr.shape == (n, n):
        if not np.allclose(arr, arr.T, rtol=1e-10, atol=1e-12 * max(1.0, float(np.abs(arr).max()))):
            raise LearningInputError(f"weight {name} must be symmetric")
        mat = 0.5 * (arr + arr.T)
    else:
        raise LearningInputError(
            f"weight {name}: expected a scalar, ({n},) or ({n}, {n}), got shape {arr.shape}"
        )
    lam = np.linalg.eigvalsh(mat)
    scale = max(1.0, float(np.abs(lam).max()))
    if definite and lam.min() <= 1e-12 * scale:
        raise LearningInputError(
            f"weight {name} must be positive definite (smallest eigenvalue {lam.min():.3g})"
        )
    if lam.min() < -1e-12 * scale:
        raise LearningInputError(
            f"weight {name} must be positive semidefinite (smallest eigenvalue {lam.min():.3g})"
        )
    return mat
