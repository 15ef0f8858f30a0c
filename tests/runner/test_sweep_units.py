"""Pieces of the sweepers without Hydra: objective reductions, launch groups, the job table, bad objective config."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ilcframe.errors import ConfigError
from ilcframe.runner.sweep.launch import consecutive_groups
from ilcframe.runner.sweep.load import format_jobs, jobs_frame
from ilcframe.runner.sweep.manifest import Job, write_manifest
from ilcframe.runner.sweep.objective import Objective


def test_objective_reductions_match_their_definitions():
    y, k = np.array([4.0, 2.0, 1.0, 0.5]), np.arange(1.0, 5.0)
    assert Objective(reduce="last").of_values(y, k) == 0.5
    assert Objective(reduce="min").of_values(y, k) == 0.5
    assert Objective(reduce="mean").of_values(y, k) == pytest.approx(7.5 / 4)
    # trapezoid over unit steps: sum - (first + last) / 2 = 7.5 - 2.25, by hand
    assert Objective(reduce="auc").of_values(y, k) == pytest.approx(5.25, abs=1e-12)
    assert Objective(reduce="auc").of_values(y[:1], k[:1]) == 4.0


@pytest.mark.parametrize(("section", "key"), [({"reduce": "median"}, "reduce"), ({"diverged": math.inf}, "diverged"),
                                              ({"metric": "x", "nope": 1}, "nope")])
def test_a_bad_objective_names_its_key(section, key):
    with pytest.raises(ConfigError, match=f"hydra.sweeper.objective.{key}"):
        Objective.from_config(section)


def test_jobs_to_launch_are_grouped_into_runs_of_consecutive_numbers():
    jobs = [Job(n, [], Path(str(n))) for n in (7, 3, 4, 9, 5, 10, 0)]
    assert [[j.num for j in g] for g in consecutive_groups(jobs)] == [[0], [3, 4, 5], [7], [9, 10]]


def test_the_job_table_keeps_a_job_that_failed_before_it_had_a_run_dir(tmp_path):
    failed = Job(1, ["learner.kLP=-1"], tmp_path / "1", message="config key 'learner.kLP': must be >= 0")
    pending = Job(0, ["learner.kLP=0.5"], tmp_path / "0")
    write_manifest(tmp_path, "grid", ["-m", "learner.kLP=0.5,-1"], [failed, pending])
    manifest = json.loads((tmp_path / "sweep.json").read_text())
    assert [j["status"] for j in manifest["jobs"]] == ["pending", "failed"]
    jobs = jobs_frame(tmp_path)
    assert list(jobs.index) == ["0", "1"] and list(jobs["status"]) == ["pending", "failed"]
    text = format_jobs(jobs)
    assert "learner.kLP=-1" in text and "must be >= 0" in text


def test_tune_finger_composes_into_a_study_of_the_three_learning_parameters():
    from hydra.utils import instantiate

    from ilcframe.config.store import compose_config
    from ilcframe.runner.sweep.study import StudySweeper

    cfg = compose_config("config", ["experiment=tune_finger"], return_hydra_config=True)
    sweeper = cfg.hydra.sweeper
    assert sweeper._target_ == "hydra_plugins.ilcframe_sweepers.IlcframeSweeper" and cfg.experiment_name == "finger"
    assert set(sweeper.params) == {"learner.kLP", "learner.kLD", "learner.q_filter.cutoff_hz"}
    study = instantiate(sweeper.study)  # the sampler becomes an optuna sampler, as when Hydra builds the sweeper
    built = StudySweeper(params=sweeper.params, **study)
    assert built.n_trials == 20 and built.objective == Objective(metric=None, reduce="auc", diverged=None)
    assert type(built.sampler).__name__ == "TPESampler"


def test_the_job_table_shortens_a_studys_long_keys_and_floats_only_for_display():
    import pandas as pd

    from ilcframe.runner.sweep.load import JOB_COLUMNS

    rows = {str(j): {"overrides": f"controller.gains.index.kp.0={v} controller.gains.index.ki.0={j} experiment=x",
                     "status": "done", "n_done": 1, "n_trials": 1, "metric": "E", "first": 0.5, "last": 0.25,
                     "message": None} for j, v in enumerate((930.0666715925304, 12.5))}
    text = format_jobs(pd.DataFrame.from_dict(rows, orient="index", columns=JOB_COLUMNS))
    assert "every job: experiment=x" in text and "swept keys under controller.gains.index." in text
    assert "kp.0=930.1 ki.0=0" in text and "kp.0=12.5 ki.0=1" in text and "930.0666" not in text
    # one swept key, or a one-part prefix: nothing is dropped
    grid = {str(j): {**rows[str(j)], "overrides": f"learner.kLP={v} learner.kLD=1"} for j, v in enumerate((0.5, -1))}
    text = format_jobs(pd.DataFrame.from_dict(grid, orient="index", columns=JOB_COLUMNS))
    assert "learner.kLP=-1" in text and "swept keys" not in text
