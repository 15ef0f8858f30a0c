"""A campaign killed with SIGKILL at arbitrary moments and resumed ends bit-identical to an uninterrupted one.

Real subprocesses (``python -m ilcframe``), killed at seeded random instants while trials are being run, logged and
committed; each resume must discard the half-done trial and continue. Compared: every ledger entry (metrics and
the sha256 of every MCAP log), every memory step (array bytes), and summary.json's trials.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from _support import ROOT, assert_runs_identical, kill_and_resume, run_cli

pytestmark = pytest.mark.slow  # end-to-end: the fast tier (-m 'not slow') skips it

N_TRIALS = 8
ARGS = ["experiment=finger", f"campaign.n_trials={N_TRIALS}", "campaign.progress=false"]


def test_sigkill_then_resume_is_bit_identical(tmp_path):
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    done = run_cli([f"hydra.run.dir={straight}", *ARGS], cwd=ROOT)
    assert done.returncode == 0, done.stderr
    kills = kill_and_resume(killed, ARGS, np.random.default_rng(2024), max_delay_s=0.06)
    assert kills >= 3, "the campaign finished before it could be killed a few times"
    assert_runs_identical(straight, killed, N_TRIALS)
    sa = json.loads((straight / "summary.json").read_text())
    sb = json.loads((killed / "summary.json").read_text())
    assert sa["trials"] == sb["trials"] and sb["status"] == "done"
    assert not [p for p in (killed / "memory").iterdir() if p.name.startswith(".tmp")]
