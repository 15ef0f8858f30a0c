"""A whole-arm campaign killed with SIGKILL during its trials and resumed ends bit-identical to an uninterrupted one.

Real subprocesses (``python -m ilcframe experiment=wholearm_asym_hexagon``, the short push reference, few trials),
killed at seeded random instants after a trial commits; each resume must discard the half-done trial and continue.
Compared exactly: every ledger entry's metrics and status, the sha256 of every MCAP log (signals, camera frames),
every memory step (all learner state: both feedforwards, the secant's points, the update count).
"""

from __future__ import annotations

import numpy as np
import pytest
from _support import ROOT, assert_runs_identical, kill_and_resume, run_cli

pytestmark = pytest.mark.slow  # end-to-end: the fast tier (-m 'not slow') skips it

N_TRIALS = 5
ARGS = [
    "experiment=wholearm_asym_hexagon",
    f"campaign.n_trials={N_TRIALS}",
    "campaign.progress=false",
    "reference.kind=push",
    "reference.push.move_s=0.5",
    "reference.push.duration_s=1.0",
    "trial.camera_rate_hz=20",
]


def test_wholearm_sigkill_then_resume_is_bit_identical(tmp_path):
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    done = run_cli([f"hydra.run.dir={straight}", *ARGS], cwd=ROOT)
    assert done.returncode == 0, done.stderr
    kills = kill_and_resume(killed, ARGS, np.random.default_rng(5), max_delay_s=0.25)
    assert kills >= 2, "the campaign finished before it could be killed twice"
    assert_runs_identical(straight, killed, N_TRIALS)
    assert "tau_T_prev" in np.load(straight / "memory" / f"{N_TRIALS:06d}" / "memory.npz").files
