"""run.json records the code a run was made with; resuming under other code warns naming what differs, and is
refused with campaign.strict_code=true. Plus the manager's contract checks on a deliberately broken experiment."""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
from _support import compose_config

from ilcframe import rundir
from ilcframe.errors import ContractError, ResumeMismatchError
from ilcframe.experiment import register_experiment
from ilcframe.runner.manager import TrialManager
from ilcframe.runner.resume import resume_config
from ilcframe.signals import TrialRecord


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("code") / "run"
    cfg = compose_config(["experiment=finger", "campaign.n_trials=1", "campaign.progress=false",
                          "plant.physics_dt=0.002", "plant.control_dt=0.01"])
    TrialManager.start(run, cfg).run()
    return run


@pytest.fixture
def finger_run(pristine, tmp_path) -> Path:
    shutil.copytree(pristine, tmp_path / "run")
    return tmp_path / "run"


def _pretend_other_code(run: Path, version: str | None = None, part: str | None = "runner") -> None:
    info = json.loads((run / "run.json").read_text())
    code = info["code"]
    if version:
        code["version"] = version
    if part:
        code["source_sha256"] = "0" * 64
        code["parts"][part] = "0" * 64
    (run / "run.json").write_text(json.dumps(info))


def test_run_json_records_version_and_source_digest(finger_run) -> None:
    code = json.loads((finger_run / "run.json").read_text())["code"]
    current = rundir.code_identity()
    assert code == current
    assert len(code["source_sha256"]) == 64 and {"runner", "config", "finger", "wholearm"} <= set(code["parts"])


def test_code_differences_name_the_changed_parts() -> None:
    cur = rundir.code_identity()
    assert rundir.code_differences(cur, cur) == []
    other = {**cur, "version": "0.0.1", "source_sha256": "x", "parts": {**cur["parts"], "tendon": "x"}}
    diffs = rundir.code_differences(other, cur)
    assert any("version '0.0.1'" in d for d in diffs) and any("in: tendon" in d for d in diffs)
    assert "no code identity" in rundir.code_differences(None, cur)[0]


def test_resume_under_changed_code_warns_by_default(finger_run, caplog) -> None:
    _pretend_other_code(finger_run, version="0.0.1", part="learning")
    with caplog.at_level(logging.WARNING, logger="ilcframe.runner.resume"):
        container = resume_config(finger_run, ["campaign.n_trials=2"])
    assert "other code" in caplog.text and "learning" in caplog.text and "0.0.1" in caplog.text
    TrialManager.open(finger_run, container).run()
    info = json.loads((finger_run / "run.json").read_text())
    assert info["code"] == rundir.code_identity()  # now made by this code, the earlier stretch kept
    assert info["code_history"][-1]["version"] == "0.0.1" and info["code_history"][-1]["until_trial"] == 1
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="ilcframe.runner.resume"):
        resume_config(finger_run, ["campaign.n_trials=3"])
    assert "other code" not in caplog.text  # the same code as the last stretch: no warning


def test_resume_under_changed_code_is_refused_when_strict(finger_run) -> None:
    _pretend_other_code(finger_run, part="finger")
    with pytest.raises(ResumeMismatchError, match=r"strict_code=true.*source changed in: finger"):
        resume_config(finger_run, ["campaign.n_trials=2", "campaign.strict_code=true"])
    assert resume_config(finger_run, ["campaign.n_trials=2"])  # the same, not strict: allowed (with a warning)


def test_strict_code_passes_when_the_code_is_the_same(finger_run) -> None:
    container = resume_config(finger_run, ["campaign.n_trials=2", "campaign.strict_code=true"])
    assert container["campaign"]["strict_code"] is True


# ---------------------------------------------------------------------------------------------- contract checks
class _Learner:
    def __init__(self, broken: str):
        self.broken = broken

    def initial(self):
        return {"u": np.zeros((4, 2))}

    def update(self, memory, record, k):
        if self.broken == "keys":
            return {"u": memory["u"] + 1, "extra": np.zeros(1)}
        if self.broken == "shape":
            return {"u": np.zeros((5, 2))}
        if self.broken == "dtype":
            return {"u": memory["u"].astype(np.float32)}
        return {"u": memory["u"] + 1}


class _Experiment:
    primary_metric = "err"

    def __init__(self, broken: str):
        self.name, self.broken, self.learner = f"broken_{broken}", broken, _Learner(broken)
        self.metrics = {"err": "error, m", "other": "another, m"}

    def run_trial(self, memory, k, rng):
        metrics = {"err": 1.0 / k, "other": 0.5}
        if self.broken == "metric":
            metrics.pop("err")
        return TrialRecord(t=np.arange(4) * 0.1, signals={"u": memory["u"]}, metrics=metrics)


for _kind in ("none", "keys", "shape", "dtype", "metric"):
    register_experiment(f"broken_{_kind}")(lambda cfg, _k=_kind: _Experiment(_k))


@pytest.mark.parametrize(("broken", "match"), [
    ("keys", r"memory keys differ .*extra: \['extra'\]"),
    ("shape", r"memory\['u'\] is \(5, 2\) float64, learner.initial\(\) gives \(4, 2\) float64"),
    ("dtype", r"float32"),
    ("metric", r"lacks declared metric\(s\) err"),
])
def test_contract_breaches_raise_at_once_and_commit_nothing(tmp_path, broken, match) -> None:
    cfg = {"experiment_name": f"broken_{broken}", "campaign": {"n_trials": 3, "progress": False}}
    manager = TrialManager.start(tmp_path / "run", cfg)
    with pytest.raises(ContractError, match=match):
        manager.run()
    assert not (tmp_path / "run" / "ledger.jsonl").exists() or not (tmp_path / "run" / "ledger.jsonl").read_text()


def test_a_contract_keeping_experiment_runs(tmp_path) -> None:
    manager = TrialManager.start(tmp_path / "run", {"experiment_name": "broken_none",
                                                    "campaign": {"n_trials": 3, "progress": False}})
    assert manager.run().n_completed == 3


def test_resume_with_a_learner_whose_memory_changed_is_refused(tmp_path) -> None:
    run = tmp_path / "run"
    TrialManager.start(run, {"experiment_name": "broken_none", "campaign": {"n_trials": 1, "progress": False}}).run()
    manager = TrialManager.open(run, resume_config(run, ["campaign.n_trials=2"]))
    manager.experiment.learner.initial = lambda: {"u": np.zeros((3, 2))}  # as if its code now made other memories
    with pytest.raises(ContractError, match="the memory loaded from memory/000001"):
        manager.run()
