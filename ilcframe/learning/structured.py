"""Lifted weights and the state-space (partially condensed, sparse) form of the norm-optimal ILC cost.

Shared by :mod:`ilcframe.learning.norm_optimal` and :mod:`ilcframe.learning.constrained`. Signals are stacked
time-first as in :mod:`ilcframe.learning.lifted`: the (n, m) record u is the vector u.reshape(-1).

Weights (:func:`lifted_weight`). A quadratic weight W (n, n) on a lifted vector is given as a scalar (w I), a
diagonal (n,) or a full symmetric (n, n) matrix, positive semidefinite (or definite where asked). Scalars and
diagonals are kept as their diagonal (checked entry by entry, no n x n matrix); a full matrix is checked by its
eigenvalues, per sample block when it is block diagonal per sample.

Model. A realisation (A, B, C, D) read with the relative-degree shift s (h_0 .. h_{s-1} = 0, refused otherwise):
error row t holds y(t + s). With Cs = C A^s and Ds = h_s (Cs = C, Ds = D for s = 0), an input change du over a
trial started from the same initial state changes the predicted error by eps = G du:

    dx(0) = 0,   dx(t+1) = A dx(t) + B du(t),   eps(t) = Cs dx(t) + Ds du(t),     t = 0 .. n-1

(:class:`ShiftedRealisation`; G = ``lifted.lifted_matrix(A, B, C, D, n, s)``).

Partial condensing (:class:`CondensedTrial`). The trial is cut into blocks b of L_b <= T samples starting at t_b;
only the block-start states X_b = dx(t_b) stay variables:

    z = (X_0, U_0, X_1, U_1, ...),          U_b = (du(t_b), .., du(t_b + L_b - 1))
    eps_b = O_L X_b + Gamma_L U_b,          X_{b+1} = A^L X_b + Psi_L U_b,          X_0 = 0

O_L = [Cs; Cs A; ..; Cs A^{L-1}], Gamma_L the (L p, L m) block lower-triangular Toeplitz matrix of h_s ..
h_{s+L-1}, Psi_L = [A^{L-1} B, .., A B, B]. So eps = M z with M block diagonal, du = E z (a selection), and the
dynamics are the sparse equality rows F z = 0. For block-diagonal-per-sample weights the norm-optimal cost
||e_k - eps||_Qe^2 + ||du||_S^2 + ||u_k + du||_R^2 is, up to a constant,

    z^T H z - 2 g^T z,     H = M^T Qe M + E^T (S + R) E,     g = M^T Qe e_k - E^T R u_k

with H block diagonal (blocks nx + L m) and F banded: a sparse KKT system whose factorisation costs O(n).
T trades the state variables (nx per block) against the size of the dense blocks (default: about 2 nx / m).
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from ilcframe.learning._validate import LearningInputError, check_array_finite
from ilcframe.learning.lifted import lifted_from_markov, markov_parameters


class Weight:
    """A symmetric PSD lifted weight W (n, n): its diagonal ``diag`` (n,), or the matrix ``full`` (n, n)."""

    def __init__(self, diag: np.ndarray | None = None, full: np.ndarray | None = None):
        if (diag is None) == (full is None):
            raise ValueError("Weight needs exactly one of diag, full")
        self.diag, self.full = diag, full

    @property
    def n(self) -> int:
        return int((self.diag if self.full is None else self.full).shape[0])

    def matvec(self, v: np.ndarray) -> np.ndarray:
        return self.diag * v if self.full is None else self.full @ v

    def dense(self) -> np.ndarray:
        return np.diag(self.diag) if self.full is None else self.full

    def plus(self, other: Weight | None) -> Weight:
        if other is None:
            return self
        if self.full is None and other.full is None:
            return Weight(diag=self.diag + other.diag)
        return Weight(full=self.dense() + other.dense())

    def add_to(self, H: np.ndarray) -> None:
        """H += W, in place."""
        if self.full is None:
            H[np.diag_indices_from(H)] += self.diag
        else:
            H += self.full

    def per_sample(self, block: int, name: str) -> sparse.csr_matrix:
        """W as a sparse matrix; refused unless block diagonal per sample (blocks ``block`` x ``block``)."""
        if self.full is None:
            return sparse.diags(self.diag, format="csr")
        blocks = _sample_blocks(self.full, block)
        if blocks is None:
            raise LearningInputError(
                f"weight {name}: the state-space form needs a weight that is block diagonal per sample (a scalar, "
                f"a diagonal or ({block}, {block}) blocks on the diagonal); this one couples samples: use the "
                "lifted G instead"
            )
        k = blocks.shape[0]
        return sparse.bsr_matrix((blocks, np.arange(k), np.arange(k + 1)), shape=(self.n, self.n)).tocsr()


def _sample_blocks(W: np.ndarray, block: int) -> np.ndarray | None:
    """The (k, block, block) diagonal blocks of W if W is block diagonal per sample, else None."""
    n = W.shape[0]
    if block < 1 or n % block:
        return None
    k = n // block
    blocks = W.reshape(k, block, k, block)[np.arange(k), :, np.arange(k), :]
    return blocks if np.count_nonzero(W) == np.count_nonzero(blocks) else None


def _check_eigenvalues(lam: np.ndarray, name: str, definite: bool) -> None:
    scale = max(1.0, float(np.abs(lam).max()))
    if definite and lam.min() <= 1e-12 * scale:
        raise LearningInputError(f"weight {name} must be positive definite (smallest eigenvalue {lam.min():.3g})")
    if lam.min() < -1e-12 * scale:
        raise LearningInputError(f"weight {name} must be positive semidefinite (smallest eigenvalue {lam.min():.3g})")


def lifted_weight(w: object, n: int, name: str, block: int = 1, definite: bool = False) -> Weight:
    """The weight ``w`` (scalar, (n,) diagonal or (n, n) symmetric) on lifted vectors of size n, checked PSD
    (PD with ``definite``); ``block``: the channels per sample, for the per-sample eigenvalue check."""
    arr = np.asarray(w, dtype=float)
    check_array_finite(np.atleast_1d(arr), name)
    if arr.ndim == 0:
        out = Weight(diag=np.full(n, float(arr)))
        _check_eigenvalues(out.diag[:1], name, definite)
        return out
    if arr.ndim == 1:
        if arr.shape != (n,):
            raise LearningInputError(f"weight {name}: a diagonal vector needs {n} entries, got {arr.shape}")
        _check_eigenvalues(arr, name, definite)
        return Weight(diag=arr.copy())
    if arr.shape != (n, n):
        raise LearningInputError(f"weight {name}: expected a scalar, ({n},) or ({n}, {n}), got shape {arr.shape}")
    if not np.allclose(arr, arr.T, rtol=1e-10, atol=1e-12 * max(1.0, float(np.abs(arr).max()))):
        raise LearningInputError(f"weight {name} must be symmetric")
    mat = 0.5 * (arr + arr.T)
    blocks = _sample_blocks(mat, block)
    lam = np.linalg.eigvalsh(blocks).ravel() if blocks is not None else np.linalg.eigvalsh(mat)
    _check_eigenvalues(lam, name, definite)
    return Weight(full=mat)


def check_definite(W: Weight, block: int, what: str) -> None:
    """Raise naming ``what`` unless W (block diagonal per sample, or diagonal) is positive definite."""
    if W.full is None:
        lam = W.diag
    else:
        blocks = _sample_blocks(W.full, block)
        lam = np.linalg.eigvalsh(blocks).ravel() if blocks is not None else np.linalg.eigvalsh(W.full)
    if lam.min() <= 1e-12 * max(1.0, float(np.abs(lam).max())):
        raise LearningInputError(f"{what} must be positive definite (smallest eigenvalue {lam.min():.3g})")


class ShiftedRealisation:
    """The realisation (A, B, C, D) read with shift s: (A, B, Cs, Ds) with eps(t) = Cs dx(t) + Ds du(t) = y(t + s)."""

    def __init__(self, A: object, B: object, C: object, D: object, shift: int = 0):
        s = int(shift)
        if s < 0:
            raise LearningInputError(f"shift must be >= 0, got {shift}")
        h = markov_parameters(A, B, C, D, s + 1)  # checks the shapes
        self.A = np.atleast_2d(np.asarray(A, dtype=float))
        self.B = np.atleast_2d(np.asarray(B, dtype=float))
        C = np.atleast_2d(np.asarray(C, dtype=float))
        for x, nm in ((self.A, "A"), (self.B, "B"), (C, "C"), (h, "Markov parameters")):
            check_array_finite(x, f"state_space {nm}")
        scale = max(float(np.abs(h).max()), float(np.abs(markov_parameters(A, B, C, D, s + 20)).max()), 1e-300)
        for i in range(s):
            if np.abs(h[i]).max() > 1e-12 * scale:
                raise LearningInputError(
                    f"shift = {s} but Markov parameter h_{i} of the realisation is nonzero (max |h_{i}| = "
                    f"{np.abs(h[i]).max():.3g}): u(t) already reaches y(t + {i}); use shift <= {i}"
                )
        self.shift = s
        self.Cs = C @ np.linalg.matrix_power(self.A, s)
        self.Ds = h[s].copy()

    @property
    def dims(self) -> tuple[int, int, int]:
        """(nx, m, p)."""
        return self.A.shape[0], self.B.shape[1], self.Cs.shape[0]

    def markov(self, count: int) -> np.ndarray:
        """h_s .. h_{s+count-1}: (count, p, m)."""
        return markov_parameters(self.A, self.B, self.Cs, self.Ds, count)

    def lifted(self, n: int) -> np.ndarray:
        """The dense lifted G (n p, n m) from du(0..n-1) to eps(0..n-1)."""
        return lifted_from_markov(self.markov(n), n, 0)

    def check_lifted(self, G: np.ndarray, n: int) -> None:
        """Refuse a lifted G whose first block column is not h_s .. h_{s+n-1} of this realisation."""
        _, m, p = self.dims
        if G.shape != (n * p, n * m):
            raise LearningInputError(f"G is {G.shape}, the state-space realisation over {n} samples gives "
                                     f"{(n * p, n * m)}")
        h = self.markov(n)
        first = G[:, :m].reshape(n, p, m)
        err = float(np.abs(first - h).max())
        if err > 1e-8 * max(1.0, float(np.abs(h).max())):
            raise LearningInputError(
                f"G and the state-space realisation disagree (max difference {err:.3g} in G's first block column): "
                "pass the realisation behind G, with the same shift"
            )


def default_block_length(nx: int, m: int) -> int:
    return int(min(32, max(2, round(2 * nx / m))))


class CondensedTrial:
    """The partially condensed variables of one trial of n samples (module docstring): M, E, F and the index map."""

    def __init__(self, model: ShiftedRealisation, n: int, block_length: int | None = None):
        nx, m, _ = model.dims
        T = default_block_length(nx, m) if block_length is None else int(block_length)
        if T < 1:
            raise LearningInputError(f"block_length must be >= 1, got {block_length}")
        if n < 1:
            raise LearningInputError(f"the trial needs n >= 1 samples, got {n}")
        self.model, self.n, self.block_length = model, n, T
        starts = np.arange(0, n, T)
        lens = np.minimum(T, n - starts)
        widths = nx + lens * m
        offs = np.concatenate([[0], np.cumsum(widths)[:-1]])
        self.n_z = int(widths.sum())
        self.u_index = np.concatenate([o + nx + np.arange(L * m) for o, L in zip(offs, lens, strict=True)])
        parts = {int(L): self._block(int(L)) for L in set(lens.tolist())}
        self.M = sparse.block_diag([parts[int(L)][0] for L in lens], format="csr")
        self.E = sparse.csr_matrix((np.ones(n * m), (np.arange(n * m), self.u_index)), shape=(n * m, self.n_z))
        rows, cols, vals = [np.arange(nx)], [np.arange(nx)], [np.ones(nx)]  # X_0 = 0
        for b in range(len(lens) - 1):
            r0 = nx * (b + 1)
            AL_Psi = parts[int(lens[b])][1]  # [A^L, Psi_L] on (X_b, U_b)
            rr, cc = np.indices(AL_Psi.shape)
            rows += [r0 + rr.ravel(), r0 + np.arange(nx)]
            cols += [offs[b] + cc.ravel(), offs[b + 1] + np.arange(nx)]
            vals += [-AL_Psi.ravel(), np.ones(nx)]
        self.F = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                   shape=(nx * len(lens), self.n_z))

    def _block(self, L: int) -> tuple[np.ndarray, np.ndarray]:
        """([O_L, Gamma_L] (L p, nx + L m), [A^L, Psi_L] (nx, nx + L m))."""
        A, B, Cs = self.model.A, self.model.B, self.model.Cs
        nx = self.model.dims[0]
        powers = [np.eye(nx)]
        for _ in range(L):
            powers.append(A @ powers[-1])
        O = np.vstack([Cs @ powers[j] for j in range(L)])
        h = self.model.markov(L)
        Gam = lifted_from_markov(h, L, 0)
        Psi = np.hstack([powers[L - 1 - i] @ B for i in range(L)])
        return np.hstack([O, Gam]), np.hstack([powers[L], Psi])

    def hessian(self, Qe: Weight, SR: Weight) -> sparse.csc_matrix:
        """H = M^T Qe M + E^T (S + R) E (n_z, n_z)."""
        _, m, p = self.model.dims
        Qs, SRs = Qe.per_sample(p, "Qe"), SR.per_sample(m, "S + R")
        return (self.M.T @ Qs @ self.M + self.E.T @ SRs @ self.E).tocsc()

    def gradient(self, Qe: Weight, R: Weight | None, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        """g = M^T Qe e - E^T R u (n_z,), from lifted u (n m,), e (n p,)."""
        g = self.M.T @ Qe.matvec(e)
        if R is not None:
            g[self.u_index] -= R.matvec(u)
        return g
