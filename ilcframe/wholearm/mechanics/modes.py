"""Control-mode assignment by the rank of the constraint matrix, SPEC §1 eqs. 4-5 (seed 001 §III).

    G_C = [ G_E  G_V ]^T                                                                             (eq. 4)
    G_C dx_O = 0                                                                                      (eq. 5)

``G_E`` and ``G_V`` are the columns of G_n for the environment contacts and the velocity-controlled finger's
contacts, so the rows of G_C are the unit normal wrenches of those contacts. If rank(G_C) = 3 the object is pinned
by the velocity finger and the environment and no positioning error is tolerated. Rule: for each candidate
assignment (left finger velocity-controlled, or right) compute rank(G_C) and choose the **smaller** rank; on a tie
the named strategy in :data:`TIE_BREAKS` decides ("keep": keep the current assignment, else the left finger;
"left" / "right": always that finger; "more_contacts": the finger touching the object at more points becomes the
velocity finger, the better support surface, then "keep").

Ranks are numerical: singular values above ``rank_tol`` times the largest (lever arms in metres, forces unitless).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ilcframe.errors import ConfigError
from ilcframe.wholearm.mechanics.contacts import Contact, contacts_of


def constraint_matrix(G: np.ndarray, contacts: tuple[Contact, ...], velocity_finger: int) -> np.ndarray:
    """G_C (k, 3): rows of G_n^T for the environment contacts and the velocity finger's contacts."""
    idx = contacts_of(contacts, None) + contacts_of(contacts, velocity_finger)
    return G[:, idx].T


def numerical_rank(M: np.ndarray, rank_tol: float = 1e-9) -> int:
    """Rank of M from its singular values (those above rank_tol * the largest)."""
    if M.size == 0:
        return 0
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > rank_tol * max(s[0], 1e-300)))


@dataclass(frozen=True)
class ModeAssignment:
    """Which finger is velocity-controlled; ``ranks[f]`` = rank(G_C) with finger f velocity-controlled."""

    velocity_finger: int
    ranks: tuple[int, int]
    tie: bool
    strategy: str

    @property
    def torque_finger(self) -> int:
        return 1 - self.velocity_finger


TieBreak = Callable[[tuple[Contact, ...], "int | None"], int]


def _keep(contacts: tuple[Contact, ...], current: int | None) -> int:
    return 0 if current is None else current


def _more_contacts(contacts: tuple[Contact, ...], current: int | None) -> int:
    n0, n1 = len(contacts_of(contacts, 0)), len(contacts_of(contacts, 1))
    return _keep(contacts, current) if n0 == n1 else (0 if n0 > n1 else 1)


TIE_BREAKS: dict[str, TieBreak] = {
    "keep": _keep,
    "left": lambda contacts, current: 0,
    "right": lambda contacts, current: 1,
    "more_contacts": _more_contacts,
}


def assign_modes(
    G: np.ndarray,
    contacts: tuple[Contact, ...],
    tie_break: str = "keep",
    current: int | None = None,
    rank_tol: float = 1e-9,
) -> ModeAssignment:
    """Choose the velocity-controlled finger by the smaller rank(G_C) (eqs. 4-5); ties by ``tie_break``.

    G (3, n) is the grasp matrix of ``contacts``; ``current`` the present velocity finger (0/1) or None.
    """
    if tie_break not in TIE_BREAKS:
        raise ConfigError("tie_break", f"unknown strategy {tie_break!r}", ", ".join(TIE_BREAKS))
    r0 = numerical_rank(constraint_matrix(G, contacts, 0), rank_tol)
    r1 = numerical_rank(constraint_matrix(G, contacts, 1), rank_tol)
    if r0 != r1:
        return ModeAssignment(0 if r0 < r1 else 1, (r0, r1), False, "rank")
    return ModeAssignment(TIE_BREAKS[tie_break](contacts, current), (r0, r1), True, tie_break)
