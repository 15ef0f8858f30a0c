"""A sparse QP with variable bounds, re-solved with new linear data every trial: PIQP.

    minimise    1/2 z^T P z + c^T z
    subject to  F z = 0,     h_l <= H z <= h_u,     x_l <= z <= x_u          (inf where a side is free)

PIQP (a proximal interior-point method) treats the variable bounds as bounds, not as constraint rows, so a QP
whose inequalities are mostly bounds on single variables (the input bounds of constrained ILC) factors a KKT
system of the variables, the equality rows and the remaining rows only. P, F and H are fixed; c and the bounds
change from one solve to the next (which sides are finite does not). Every solve sets PIQP up afresh (about a
quarter of a solve's time): a solver re-used through ``update`` keeps internal state from its last solve and
returns results that differ in the last bits from a fresh one's, and a resumed campaign must reproduce its updates
bit for bit. A solve is therefore a pure function of (c, h_l, h_u, x_l, x_u).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import piqp
from scipy import sparse

#: PIQP settings for every solve: tight tolerances (the ILC update is compared with cvxpy to 1e-7)
SETTINGS = {"eps_abs": 1e-9, "eps_rel": 1e-10, "eps_duality_gap_abs": 1e-9, "eps_duality_gap_rel": 1e-10,
            "max_iter": 200, "verbose": False}


@dataclass(frozen=True)
class BoxSolve:
    """One solve: the minimiser (None unless solved), PIQP's status and iterations, the time of set-up and solve (s)."""

    x: np.ndarray | None
    status: str
    iterations: int
    solve_time: float


class SparseBoxQP:
    """The QP of the module docstring on fixed P (n, n; its upper triangle is used), F (n_eq, n) and H (n_h, n).

    ``h_l``, ``h_u`` (n_h,), ``x_l``, ``x_u`` (n,): bounds that fix which sides are finite; each solve gives its
    own values, with the same pattern (a change of pattern is refused: it would be another problem)."""

    def __init__(self, P: sparse.spmatrix, F: sparse.spmatrix, H: sparse.spmatrix, h_l: np.ndarray, h_u: np.ndarray,
                 x_l: np.ndarray, x_u: np.ndarray):
        self.n = P.shape[0]
        self._matrices = (sparse.triu(P, format="csc"), sparse.csc_matrix(F), sparse.csc_matrix(H))
        self._finite = tuple(np.isfinite(v) for v in (h_l, h_u, x_l, x_u))

    def solve(self, c: np.ndarray, h_l: np.ndarray, h_u: np.ndarray, x_l: np.ndarray, x_u: np.ndarray) -> BoxSolve:
        for v, finite in zip((h_l, h_u, x_l, x_u), self._finite, strict=True):
            if not np.array_equal(np.isfinite(v), finite):
                raise ValueError("a bound changed between free and finite after set-up")
        P, F, H = self._matrices
        solver = piqp.SparseSolver()
        for key, value in SETTINGS.items():
            setattr(solver.settings, key, value)
        t0 = time.perf_counter()
        solver.setup(P, c, F, np.zeros(F.shape[0]), H, h_l, h_u, x_l, x_u)
        status = solver.solve()
        seconds = time.perf_counter() - t0
        info = solver.result.info
        solved = status == piqp.PIQP_SOLVED
        x = np.array(solver.result.x, dtype=float) if solved else None
        return BoxSolve(x, status.name, int(info.iter), seconds)
