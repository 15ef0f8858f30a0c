"""Every registered experiment keeps the experiment contract for one reduced trial run by the trial manager: its
record carries every declared metric as a number, and its learner's memories (initial and after the update) keep
one set of keys, shapes and dtypes. The manager's own checks (ilcframe.runner.manager.check_record /
check_memory) run on every trial; tests/runner/test_contract_code_digest.py shows them refusing a broken record or
learner with ContractError."""

from __future__ import annotations

import numpy as np
import pytest
from _support import compose_config

from ilcframe.bench.fuzz import experiment_files
from ilcframe.rundir import read_ledger
from ilcframe.runner.manager import TrialManager, memory_spec

#: per experiment file: overrides that keep one trial short (the same physics, shorter or smaller)
REDUCED = {
    "finger": ["plant.physics_dt=0.002", "plant.control_dt=0.01"],
    "hand_ilc": ["hand.tf=2.0"],
    "tendon_tap_fbsde": ["controller.iterations=20"],
    "tendon_tap_mppi": ["controller.n_samples=64", "controller.warmup_iterations=5"],
    "tendon_tap_mppi_data_note": ["controller.n_samples=64", "controller.warmup_iterations=5"],
    "tendon_tap_ilc": ["controller.max_iter=20"],
    "tendon_tap_ilqg": ["controller.max_iter=20"],
    "wholearm_asym_hexagon": ["reference.kind=push", "reference.push.move_s=0.3", "reference.push.duration_s=0.6",
                              "trial.camera_rate_hz=20"],
    "wholearm_regular_hexagon": ["reference.kind=push", "reference.push.move_s=0.3",
                                 "reference.push.duration_s=0.6", "trial.camera_rate_hz=20"],
    # the roll's rig has a stop where the push slides the object: the push on the plain rig (the same builder)
    "wholearm_regular_hexagon_roll": ["rig=two_finger", "task.rig=two_finger", "reference.kind=push",
                                      "reference.push.move_s=0.3", "reference.push.duration_s=0.6",
                                      "trial.camera_rate_hz=20"],
}


def _cfg(name: str):
    return compose_config([f"experiment={name}", "campaign.n_trials=1", "campaign.progress=false",
                           *REDUCED.get(name, [])])


@pytest.mark.parametrize("name", experiment_files())
def test_one_reduced_trial_keeps_the_contract(tmp_path, name) -> None:
    manager = TrialManager.start(tmp_path / "run", _cfg(name))
    exp = manager.experiment
    assert exp.primary_metric in exp.metrics
    spec = memory_spec(exp.learner.initial())
    result = manager.run()  # the manager checks every record and memory (ContractError otherwise)
    assert result.n_completed == 1
    entry = read_ledger(manager.ledger_path).entries[0]
    assert entry["status"] == "ok", (name, entry["status"])
    assert set(exp.metrics) <= set(entry["metrics"]), (name, sorted(entry["metrics"]))
    assert all(isinstance(v, float) for v in entry["metrics"].values())
    after = manager.memory.load(1)
    assert {k: (v.shape, v.dtype) for k, v in after.items()} == spec
    assert all(np.all(np.isfinite(v)) for v in after.values())
