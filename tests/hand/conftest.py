"""Fixtures shared by the hand tests: the SPEC §2 hand and its reference trajectories (built once per module)."""

from __future__ import annotations

import pytest
from _support import CONF
from omegaconf import OmegaConf

from ilcframe.hand.config import load_hand
from ilcframe.hand.reference import hand_references


@pytest.fixture(scope="module")
def hand():
    return load_hand(OmegaConf.load(CONF / "hand" / "chen_naidu2014.yaml"))


@pytest.fixture(scope="module")
def refs(hand):
    return hand_references(hand)
