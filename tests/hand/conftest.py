"""Fixtures shared by the hand tests: the SPEC §2 hand and its reference trajectories (built once per module)."""

from __future__ import annotations

import pytest

from ilcframe.config.store import compose_group
from ilcframe.hand.config import load_hand
from ilcframe.hand.reference import hand_references


@pytest.fixture(scope="module")
def hand():
    return load_hand(compose_group("hand", "chen_naidu2014"))


@pytest.fixture(scope="module")
def refs(hand):
    return hand_references(hand)
