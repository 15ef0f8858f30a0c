"""Norm-optimal ILC on a lifted plant (beyond the papers; Amann, Owens & Rogers' formulation).

Lifted plant e = r - G u - (free response), G (n p x n m) from ``ilcframe.learning.lifted``. After trial k the
next input minimises, with the model predicting e_{k+1} = e_k - G (u_{k+1} - u_k),

    J(u_{k+1}) = ||e_{k+1}||_Qe^2 + ||u_{k+1} - u_k||_S^2 + ||u_{k+1}||_R^2        (||v||_W^2 = v^T W v)

Setting the gradient to zero gives, with H = G^T Qe G + S + R (positive definite),

    u_{k+1} = u_k + H^-1 ( G^T Qe e_k - R u_k )          (R = 0: u_{k+1} = u_k + (G^T Qe G + S)^-1 G^T Qe e_k)

With R = 0 the error falls monotonically in the Qe-norm on the model: ||e_{k+1}||_Qe <= ||e_k||_Qe (compare J
at u_{k+1} with J at u_k); with R > 0 the iteration trades the error for input size and converges to a nonzero
error. The learning matrix L = H^-1 G^T Qe (``NormOptimalILC.learning_matrix``) feeds
``convergence.analyze_convergence``.

Two forms compute the same update (``NormOptimalILC.form``):

- ``"dense"`` (a lifted G): H is formed once (G^T diag(Qe) G as one symmetric product for a diagonal Qe),
  Cholesky-factored, and L = H^-1 G^T Qe (and H^-1 R, with R) kept: O((n m)^3) once; each update is one
  matrix-vector product (two with R), O(n^2 m p).
- ``"state_space"`` (``state_space=(A, B, C, D)``): the same minimiser from the sparse, partially condensed
  form of :mod:`ilcframe.learning.structured` (block-start states and input changes z, dynamics F z = 0): the
  KKT system

      [ H_z  F^T ] [ z      ]   [ M^T Qe e_k - E^T R u_k ]
      [ F    0   ] [ lambda ] = [ 0                      ],        du = E z,

  is LU-factored once (sparse, O(n)); each update is one forward/back substitution, O(n). Weights must be
  block diagonal per sample there (scalar, diagonal, or (p, p) / (m, m) blocks) and S + R positive definite.

Weights Qe, S, R: a scalar (w I), a diagonal vector or a full symmetric matrix on the lifted vectors; Qe and R
positive semidefinite, H positive definite (S positive definite suffices). Every update is a pure function of
(u_k, e_k): the cached factor depends on the model and the weights only.

Trial records and the shift (``shift`` s): with G the s-shifted model of n = N - s samples (u(0..N-s-1) ->
e(s..N-1)), ``update`` takes whole records u_k (N, m), e_k (N, p), updates u(0..N-s-1) from e(s..N-1) and
gives the last s inputs (which reach no recorded error) the increment of the last updated sample, so the
feedforward stays continuous at its end. With s = 0, G covers the N samples directly. The realisation is read
with the same shift (error row t is y(t + s); h_0 .. h_{s-1} must vanish).
"""

from __future__ import annotations

import numpy as np
from scipy import linalg, sparse
from scipy.sparse import linalg as splinalg

from ilcframe.learning._lifted_io import as_lifted_matrix
from ilcframe.learning._validate import LearningInputError, as_signal, restore
from ilcframe.learning.structured import CondensedTrial, ShiftedRealisation, Weight, check_definite, lifted_weight


class NormOptimalILC:
    """The norm-optimal update with its factorisation cached (module docstring).

    ``G``: the (n p, n m) lifted plant, n = N - shift; or None with ``state_space=(A, B, C, D)`` and
    ``n_samples`` = N (the record length ``update`` takes). With both, the realisation is used (and checked
    against G's first block column). ``block_length``: samples per condensed block of the state-space form
    (None: about 2 nx / m).
    """

    def __init__(
        self, G: np.ndarray | None, Qe: object, S: object, R: object | None = None, shift: int = 0, *,
        state_space: tuple[np.ndarray, ...] | None = None, n_samples: int | None = None,
        block_length: int | None = None,
    ):
        if shift < 0:
            raise LearningInputError(f"shift must be >= 0, got {shift}")
        self.shift = int(shift)
        self.G = None if G is None else as_lifted_matrix(G, "G")
        if state_space is None:
            if self.G is None:
                raise LearningInputError("norm-optimal ILC needs a lifted G or state_space=(A, B, C, D)")
            self.form = "dense"
            self._init_dense(Qe, S, R)
            return
        self.form = "state_space"
        self._ss = ShiftedRealisation(*_four(state_space), shift=self.shift)
        _, m, p = self._ss.dims
        if self.G is not None:
            n = self.G.shape[1] // m
            self._ss.check_lifted(self.G, n)
            if n_samples is not None and int(n_samples) - self.shift != n:
                raise LearningInputError(f"n_samples = {n_samples} with shift {self.shift} needs G over "
                                         f"{int(n_samples) - self.shift} samples, G has {n}")
        else:
            if n_samples is None:
                raise LearningInputError("state_space without G needs n_samples (N, the record length)")
            n = int(n_samples) - self.shift
            if n < 1:
                raise LearningInputError(f"n_samples = {n_samples} leaves no sample after shift {self.shift}")
        self._init_state_space(n, m, p, Qe, S, R, block_length)

    @classmethod
    def from_state_space(
        cls, A: object, B: object, C: object, D: object, n_samples: int, Qe: object, S: object,
        R: object | None = None, shift: int = 0, block_length: int | None = None,
    ) -> NormOptimalILC:
        """The state-space form for records of ``n_samples`` = N samples (D may be None: zero)."""
        return cls(None, Qe, S, R, shift, state_space=(A, B, C, D), n_samples=n_samples,
                   block_length=block_length)

    def _init_dense(self, Qe: object, S: object, R: object | None) -> None:
        G = self.G
        n_y, n_u = G.shape
        self.Qe = lifted_weight(Qe, n_y, "Qe")
        self.S = lifted_weight(S, n_u, "S")
        self.R = None if R is None else lifted_weight(R, n_u, "R")
        if self.Qe.full is None:
            Gw = G * np.sqrt(self.Qe.diag)[:, None]
            H = Gw.T @ Gw
        else:
            H = (G.T @ self.Qe.full) @ G
        self.S.plus(self.R).add_to(H)
        try:
            factor = linalg.cho_factor(H, lower=True, overwrite_a=True, check_finite=False)
        except linalg.LinAlgError as exc:
            raise LearningInputError(
                "norm-optimal ILC: G^T Qe G + S + R is not positive definite; make S positive definite"
            ) from exc
        self._L = linalg.cho_solve(factor, _gt_weighted(G, self.Qe), check_finite=False)
        self._HR = None if self.R is None else linalg.cho_solve(factor, self.R.dense(), check_finite=False)
        for a in (self._L, self._HR):
            if a is not None:
                a.flags.writeable = False
        self.n, self.m, self.p = None, None, None

    def _init_state_space(self, n: int, m: int, p: int, Qe, S, R, block_length) -> None:
        self.n, self.m, self.p = n, m, p
        self.Qe = lifted_weight(Qe, n * p, "Qe", block=p)
        self.S = lifted_weight(S, n * m, "S", block=m)
        self.R = None if R is None else lifted_weight(R, n * m, "R", block=m)
        SR = self.S.plus(self.R)
        check_definite(SR, m, "norm-optimal ILC in state-space form: S + R")
        self._trial = CondensedTrial(self._ss, n, block_length)
        F = self._trial.F
        K = sparse.bmat([[self._trial.hessian(self.Qe, SR), F.T], [F, None]], format="csc")
        self._lu = splinalg.splu(K)
        self._n_eq = F.shape[0]

    @property
    def lifted_shape(self) -> tuple[int, int]:
        """(n p, n m): the lifted error and input sizes an update works on."""
        if self.form == "dense":
            return self.G.shape
        return (self.n * self.p, self.n * self.m)

    @property
    def learning_matrix(self) -> np.ndarray:
        """L = H^-1 G^T Qe (n_u, n_y), read-only: the update is u_{k+1} = u_k + L e_k - H^-1 R u_k.

        Dense in both forms (for the state-space form it is built now from the realisation: O(n^3), for analysis)."""
        if self.form == "dense":
            return self._L
        G = self._ss.lifted(self.n)
        GtQ = _gt_weighted(G, self.Qe)
        H = GtQ @ G
        self.S.plus(self.R).add_to(H)
        return linalg.cho_solve(linalg.cho_factor(H, lower=True), GtQ)

    def increment(self, u_lifted: np.ndarray, e_lifted: np.ndarray) -> np.ndarray:
        """Delta u = H^-1 (G^T Qe e - R u) on lifted vectors u (n_u,), e (n_y,)."""
        if self.form == "dense":
            du = self._L @ e_lifted
            return du if self._HR is None else du - self._HR @ u_lifted
        g = self._trial.gradient(self.Qe, self.R, u_lifted, e_lifted)
        sol = self._lu.solve(np.concatenate([g, np.zeros(self._n_eq)]))
        return sol[self._trial.u_index]

    def update(self, u_k: np.ndarray, e_k: np.ndarray) -> np.ndarray:
        """u_{k+1} from trial k's record: u_k (N,) or (N, m), e_k (N,) or (N, p); returns the shape of u_k."""
        u, u_1d = as_signal(u_k, "u_k")
        e, _ = as_signal(e_k, "e_k")
        n, m = u.shape
        p = e.shape[1]
        s = self.shift
        n_eff = n - s
        if e.shape[0] != n:
            raise LearningInputError(f"u_k has {n} samples but e_k has {e.shape[0]}; they must match")
        if n_eff < 1 or self.lifted_shape != (n_eff * p, n_eff * m):
            what = "G" if self.form == "dense" else f"the state-space model (built for {self.n + s} samples)"
            raise LearningInputError(
                f"{what} is {self.lifted_shape} lifted, but a record of N = {n} samples with {m} inputs, {p} "
                f"outputs and shift {s} needs G of shape {(n_eff * p, n_eff * m)} (lifted_matrix(..., N - shift, "
                "shift))"
            )
        du = self.increment(u[:n_eff].reshape(-1), e[s:].reshape(-1)).reshape(n_eff, m)
        u_next = u.copy()
        u_next[:n_eff] += du
        u_next[n_eff:] += du[-1]
        return restore(u_next, u_1d)


def _gt_weighted(G: np.ndarray, Qe: Weight) -> np.ndarray:
    """G^T Qe."""
    return (G * Qe.diag[:, None]).T if Qe.full is None else G.T @ Qe.full


def _four(state_space: object) -> tuple[object, object, object, object]:
    ss = tuple(state_space)  # type: ignore[arg-type]
    if len(ss) not in (3, 4):
        raise LearningInputError(f"state_space must be (A, B, C, D) (or (A, B, C)), got {len(ss)} entries")
    return ss if len(ss) == 4 else (*ss, None)  # type: ignore[return-value]


def norm_optimal_step(
    u_k: np.ndarray,
    e_k: np.ndarray,
    G: np.ndarray,
    Qe: object,
    S: object,
    R: object | None = None,
    shift: int = 0,
) -> np.ndarray:
    """One norm-optimal update (see :class:`NormOptimalILC`, which caches the factor across trials)."""
    return NormOptimalILC(G, Qe, S, R=R, shift=shift).update(u_k, e_k)
