"""The trial manager in-process on the real `finger` experiment (reduced trial counts)."""

from __future__ import annotations

import dataclasses
import itertools
import json

import numpy as np
import pytest
from _support import compose_config

from ilcframe.errors import DivergenceError, ResumeMismatchError, RunDirError
from ilcframe.experiment import register_experiment
from ilcframe.finger import campaign as finger
from ilcframe.rundir import MemoryStore
from ilcframe.runner.manager import TrialManager
from ilcframe.runner.resume import resume_config


def _cfg(*overrides):
    return compose_config(["experiment=finger", "campaign.progress=false", *overrides])


def test_campaign_writes_the_run_layout_and_learns(tmp_path):
    run = tmp_path / "run"
    result = TrialManager.start(run, _cfg("campaign.n_trials=6")).run()
    assert result.status == "done" and result.n_completed == 6
    for name in ("run.json", "run_config.yaml", "ledger.jsonl", "summary.json", "convergence.png", "memory/last"):
        assert (run / name).exists(), name
    assert sorted(p.name for p in (run / "logs").iterdir()) == [f"trial_{k:06d}.mcap" for k in range(1, 7)]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["experiment"] == "finger" and summary["status"] == "done" and summary["n_trials"] == 6
    assert "rms_joint_error_rad" in summary["metrics"]
    errs = [t["rms_joint_error_rad"] for t in summary["trials"]]
    assert [t["k"] for t in summary["trials"]] == list(range(1, 7))
    # PD-type ILC on this plant: the error falls monotonically and by > 5x within 6 trials (measured ~11x)
    assert all(b < a for a, b in itertools.pairwise(errs))
    assert errs[-1] < errs[0] / 5
    assert json.loads((run / "run.json").read_text())["status"] == "done"
    assert MemoryStore(run).last() == 6


def test_start_refuses_an_existing_run(tmp_path):
    TrialManager.start(tmp_path, _cfg("campaign.n_trials=1")).run()
    with pytest.raises(RunDirError, match="resume="):
        TrialManager.start(tmp_path, _cfg("campaign.n_trials=1"))


def test_tolerance_stops_early(tmp_path):
    result = TrialManager.start(tmp_path, _cfg("campaign.n_trials=12", "campaign.tol=0.03")).run()
    assert result.status == "converged" and result.n_completed < 12


def test_divergence_keeps_the_last_good_memory(tmp_path):
    # a huge unfiltered learning gain: the error explodes within a few trials
    cfg = _cfg("campaign.n_trials=10", "learner.kLP=400", "learner.kLD=0", "learner.q_filter.cutoff_hz=null",
               "campaign.divergence_factor=3")
    mgr = TrialManager.start(tmp_path, cfg)
    with pytest.raises(DivergenceError, match="memory/last still holds"):
        mgr.run()
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "diverged"
    k_bad = info["diverged"]["k"]
    committed = [json.loads(x)["k"] for x in (tmp_path / "ledger.jsonl").read_text().splitlines()]
    assert committed == list(range(1, k_bad))
    assert MemoryStore(tmp_path).last() == k_bad - 1
    assert not (tmp_path / "memory" / f"{k_bad:06d}").exists()


def test_resume_accepts_more_trials_and_refuses_other_changes(tmp_path):
    TrialManager.start(tmp_path, _cfg("campaign.n_trials=2")).run()
    with pytest.raises(ResumeMismatchError) as e:
        resume_config(tmp_path, ["learner.kLD=2.0", "plant.tilt_deg=20", "campaign.n_trials=5"])
    assert "learner.kLD" in str(e.value) and "plant.tilt_deg" in str(e.value)
    assert "campaign.n_trials" not in str(e.value).split("may change")[0]
    with pytest.raises(ResumeMismatchError, match=r"campaign\.seed"):
        resume_config(tmp_path, ["campaign.seed=3"])
    container = resume_config(tmp_path, ["campaign.n_trials=4"])
    result = TrialManager.open(tmp_path, container).run()
    assert result.n_completed == 4


def test_resume_refuses_a_hand_edited_config(tmp_path):
    TrialManager.start(tmp_path, _cfg("campaign.n_trials=1")).run()
    p = tmp_path / "run_config.yaml"
    p.write_text(p.read_text().replace("kLP: 1.0", "kLP: 2.0"))
    with pytest.raises(RunDirError, match="edited"):
        resume_config(tmp_path, [])


class _FaultyFinger:
    """The finger experiment, with trial 2 reported as failed (as a dropped object would be)."""

    def __init__(self, inner):
        self.inner = inner
        self.name, self.metrics, self.primary_metric = "finger", inner.metrics, inner.primary_metric
        self.learner = inner.learner

    def run_trial(self, memory, k, rng):
        rec = self.inner.run_trial(memory, k, rng)
        if k == 2:
            return dataclasses.replace(rec, status="failed", info={**rec.info, "fault": "object dropped (test)"})
        return rec


@register_experiment("test_faulty_finger")
def _build_faulty(cfg):
    return _FaultyFinger(finger.build(cfg))


@pytest.mark.parametrize("policy", ["continue", "stop"])
def test_failed_trial_is_ledgered_and_does_not_touch_the_memory(tmp_path, policy):
    cfg = _cfg("campaign.n_trials=4", f"campaign.fault_policy={policy}", "experiment_name=test_faulty_finger")
    result = TrialManager.start(tmp_path, cfg).run()
    lines = [json.loads(x) for x in (tmp_path / "ledger.jsonl").read_text().splitlines()]
    assert lines[1]["status"] == "failed" and lines[1]["fault"] == "object dropped (test)"
    store = MemoryStore(tmp_path)
    m1, m2 = store.load(1), store.load(2)
    assert all(np.array_equal(m1[k], m2[k]) for k in m1)  # the failed trial taught nothing
    if policy == "stop":
        assert result.status == "stopped" and len(lines) == 2
    else:
        assert result.status == "done" and len(lines) == 4
