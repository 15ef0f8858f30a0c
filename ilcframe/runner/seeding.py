"""Deterministic per-trial random generators from one campaign seed.

Trial k (k = 1, 2, ...) uses ``Generator(PCG64(SeedSequence(seed, spawn_key=(k,))))``, which is exactly the k-th
child ``SeedSequence(seed).spawn(k + 1)[k]`` without spawning the k children before it: the stream of a trial
depends only on (seed, k), so a resumed campaign draws the same numbers as one that ran straight through.
"""

from __future__ import annotations

import numpy as np


def trial_rng(seed: int, k: int) -> np.random.Generator:
    """The Generator for trial ``k`` (1-based) of the campaign seeded with ``seed``."""
    if k < 1:
        raise ValueError(f"trial index k must be >= 1, got {k}")
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(k,))))
