"""The hand's PID tuning study (conf/experiment/tune_hand_pid.yaml) and the GA-vs-TPE comparison.

- A study trial's run is the GA's fitness: a one-trial ``hand_ilc`` campaign of the index finger under computed-torque
  PID on a plant equal to the model gives E (SPEC eq. 22) equal to the closed form of ``pid_error_exact``
  (modal/Gramian solution of the error ODE, no simulation) to 1e-4 relative (the ODE's rtol is 1e-5).
- The study runs through Hydra (2 study trials, in a subprocess): both are complete in SQLite, told the E that their
  run dirs hold.
- The comparison's bookkeeping: the same budget for both, best-so-far non-increasing, the kept best gains give the
  best value.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import optuna
import pytest
from omegaconf import OmegaConf
from optuna.trial import TrialState

from ilcframe.config.store import compose_config
from ilcframe.errors import ConfigError, DivergenceError
from ilcframe.experiment import build_experiment
from ilcframe.hand.compare import exact_pid_error
from ilcframe.hand.ga import GAConfig
from ilcframe.hand.pid import PIDGains
from ilcframe.hand.tuner_comparison import compare
from ilcframe.runner.manager import TrialManager
from ilcframe.runner.sweep.load import job_state
from ilcframe.runner.sweep.objective import Objective
from ilcframe.runner.sweep.storage import open_storage

GAINS = {"kp": [300.0, 120.0, 40.0], "ki": [20.0, 5.0, 1.0], "kd": [60.0, 30.0, 10.0]}


def _gain_overrides(gains: dict) -> list[str]:
    return [f"controller.gains.index.{k}.{j}={v}" for k, values in gains.items() for j, v in enumerate(values)]


def test_a_study_trial_is_the_gas_fitness(refs, hand):
    cfg = compose_config("config", ["experiment=tune_hand_pid", *_gain_overrides(GAINS)])
    exp = build_experiment(cfg)
    assert list(exp.hand.fingers) == ["index"]
    record = exp.run_trial(exp.learner.initial(), 1, np.random.default_rng(0))
    exact = exact_pid_error(refs["index"], hand.tf - hand.t0)(PIDGains(*(np.array(GAINS[k]) for k in GAINS)))
    assert record.metrics["total_error_E"] == pytest.approx(exact, rel=1e-4)
    assert set(m for m in record.metrics if m.startswith("E_")) == {"E_index"}


def test_an_unknown_active_finger_is_named():
    with pytest.raises(ConfigError, match=r"hand\.active.*pinky"):
        build_experiment(compose_config("config", ["experiment=tune_hand_pid", "hand.active=[pinky]"]))


@pytest.mark.slow
def test_the_study_runs_and_tells_each_run_dirs_E(tmp_path):
    sweep = tmp_path / "study"
    proc = subprocess.run(
        [sys.executable, "-m", "ilcframe", "-m", "experiment=tune_hand_pid", f"hydra.sweep.dir={sweep}",
         "hydra.sweeper.study.n_trials=2"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300, env={**os.environ, "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    study = optuna.load_study(study_name="tune_hand_pid", storage=open_storage(f"sqlite:///{sweep / 'study.db'}"))
    trials = study.get_trials(deepcopy=False)
    assert [t.state for t in trials] == [TrialState.COMPLETE] * 2
    for t in trials:
        summary = json.loads((sweep / str(t.number) / "summary.json").read_text())
        assert t.value == pytest.approx(summary["trials"][-1]["total_error_E"], rel=1e-12)
        saved = OmegaConf.load(sweep / str(t.number) / "run_config.yaml")
        assert list(saved.controller.gains.index.kp) == pytest.approx([t.params[f"controller.gains.index.kp.{j}"]
                                                                       for j in range(3)])


def test_the_comparison_gives_both_tuners_the_same_budget(refs, hand):
    fitness = exact_pid_error(refs["index"], hand.tf - hand.t0)
    cmp = compare(fitness, 3, GAConfig(population=6, generations=2), seeds=[0], n_startup_trials=4)
    (ga,), (tpe,) = cmp.ga, cmp.tpe
    assert ga.best_so_far.size == tpe.best_so_far.size == 6 + 2 * (6 - 2)
    for run in (ga, tpe):
        assert np.all(np.diff(run.best_so_far) <= 0)
        assert fitness(run.best_gains) == run.best
    (row,) = cmp.rows()
    assert row["ga_evaluations_to_ga_best"] <= row["ga_evaluations"]


def test_unstable_gains_end_the_run_as_diverged(tmp_path):
    """KI > KP KD on joint 1: s^3 + KD s^2 + KP s + KI has roots in the right half plane (Routh-Hurwitz), so the
    error grows until a joint passes DIVERGED_ANGLE_RAD; the run is marked diverged, nothing of trial 1 committed."""
    unstable = {**GAINS, "ki": [423.0, 5.0, 1.0], "kp": [46.7, 120.0, 40.0], "kd": [3.26, 30.0, 10.0]}
    manager = TrialManager.start(tmp_path / "run", compose_config("config", ["experiment=tune_hand_pid",
                                                                             *_gain_overrides(unstable)]))
    with pytest.raises(DivergenceError, match="joint angles beyond 50 rad"):
        manager.run()
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert info["status"] == "diverged" and info["diverged"]["k"] == 1
    ledger = tmp_path / "run" / "ledger.jsonl"
    assert not ledger.exists() or ledger.read_text() == ""
    # what a study reads of it: the value told for a diverged run, and the job table's row
    assert Objective(metric=None, reduce="last", diverged=100.0).of_run(tmp_path / "run") == 100.0
    assert job_state(tmp_path / "run")["status"] == "diverged"
