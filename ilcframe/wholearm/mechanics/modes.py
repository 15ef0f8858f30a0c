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

The mode vocabularies of the whole-arm area live here: :class:`ControlMode` (how one finger is driven; the two
fingers exchanging theirs is a *control-mode swap*) and :class:`ManipulationMode` (how the torque finger holds the
object). Both are ``IntEnum``: plan files and logs store the int, configs and logs show the label.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Self

import numpy as np

from ilcframe.errors import ConfigError
from ilcframe.wholearm.mechanics.contacts import Contact, contacts_of


class _LabelledMode(enum.IntEnum):
    """An ``IntEnum`` shown as its :attr:`label` (``str``, ``format``, logs); :meth:`parse` reads a member, its int,
    its label or its name."""

    @property
    def label(self) -> str:
        """The member's name in lower case, words joined by "-" ("quasi-static")."""
        return self.name.lower().replace("_", "-")

    def __str__(self) -> str:
        return self.label

    def __format__(self, spec: str) -> str:
        return format(self.label, spec)

    @classmethod
    def labels(cls) -> tuple[str, ...]:
        """The labels in the order of the ints."""
        return tuple(m.label for m in cls)

    @classmethod
    def parse(cls, value: object) -> Self:
        """The member ``value`` names: a member, its int (as plan files and logs store it), its label, or its
        name ("quasi-static", "quasi_static" and "QUASI_STATIC" alike); ValueError naming the choices otherwise."""
        if isinstance(value, cls):
            return value
        if isinstance(value, str):
            member = cls.__members__.get(value.strip().upper().replace("-", "_"))
            if member is not None:
                return member
        elif isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            if int(value) in cls._value2member_map_:
                return cls(int(value))
        choices = ", ".join(f"{m.label} ({int(m)})" for m in cls)
        raise ValueError(f"{value!r} is not a {cls.__name__}: one of {choices}")


class ControlMode(_LabelledMode):
    """How one finger's driver is commanded (eq. 6): ``VELOCITY`` tracks a joint reference (PD + feedforward),
    ``TORQUE`` applies its feedforward torque only. Eqs. 4-5 make one finger velocity-controlled and the other
    torque-controlled; a control-mode swap is where the two exchange these modes."""

    VELOCITY = 0
    TORQUE = 1


class ManipulationMode(_LabelledMode):
    """How the torque finger's torque holds the object (SPEC §1 "Manipulation modes"): ``QUASI_STATIC`` inside
    its torque range (eqs. 2-3), ``DYNAMIC`` beyond the range's pushing end (a push), ``CAGING`` short of its
    releasing end (gravity turns the object, the fingers and the environment only confine it)."""

    QUASI_STATIC = 0
    DYNAMIC = 1
    CAGING = 2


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
