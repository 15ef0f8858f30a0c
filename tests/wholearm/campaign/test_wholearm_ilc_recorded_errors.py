"""The default campaign learns as it did: each trial's RMS object position error (true pose) against the numbers
recorded on commit 191dce2, whose code gave these values to the last digit (the experiment built the same way,
trials 1-4, seed 0, the plan made by the default planner settings of the experiment).

Tolerance: 5 % per trial, the bound a change to the camera emulation or the trial loop may move them by while the
learning is unchanged (a change that keeps the arithmetic keeps them exactly). Speed work on the whole-arm trial
is checked against this test; the speed itself is measured by ``python -m ilcframe.bench wholearm``.
"""

from __future__ import annotations

import pytest

from ilcframe.config.store import compose_config
from ilcframe.experiment import build_experiment
from ilcframe.runner.seeding import trial_rng

#: rms_object_position_error_m of trials 1-4 (m), recorded on 191dce2 (2-core x86_64 VM, Python 3.11)
RECORDED = (0.0055567208944913024, 0.0060705396510067665, 0.005397068465922819, 0.00472786911065434)


def test_the_default_campaign_keeps_its_recorded_errors(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the plan cache is relative to the working directory
    exp = build_experiment(compose_config("config", ["experiment=wholearm_asym_hexagon", "campaign.progress=false"]))
    memory = exp.learner.initial()
    got = []
    for k in range(1, len(RECORDED) + 1):
        rec = exp.run_trial(memory, k, trial_rng(0, k))
        got.append(rec.metrics["rms_object_position_error_m"])
        memory = exp.learner.update(memory, rec, k)
    assert got == pytest.approx(RECORDED, rel=0.05)
    assert got[-1] < got[0]  # learning: trial 4 below trial 1 (the full campaign's 17 trials reach 12 %)
