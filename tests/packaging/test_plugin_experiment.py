"""An experiment from another package: tests/plugin_pkg is installed (beside the venv) and run through the CLI.

The plugin offers ``demo_oscillator`` through the ``ilcframe.experiments`` entry-point group and ships its
config directory as a package; the user adds it to Hydra's search path. It picks its learning law by name from
ilcframe's learner registry (``learner.name``), declaring its plant model. The campaign runs under two laws, each
resumed with more trials and compared, bit for bit, with a campaign that ran straight through.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from _support import PLUGIN_SEARCHPATH as SEARCHPATH
from _support import assert_runs_identical, run_cli


def _trials(run):
    return json.loads((run / "summary.json").read_text())["trials"]


#: law -> the overrides selecting it: the shipped config is PD-type, so another law drops the keys it lacks
LAWS = {"pd_type": ["learner.name=pd_type"],
        "norm_optimal": ["learner.name=norm_optimal", "~learner.kLP", "~learner.kLD"],
        "constrained": ["learner.name=constrained", "~learner.kLP", "~learner.kLD", "~learner.q_filter",
                        "+learner.u_max=1.5", "+learner.u_min=-1.5"]}


@pytest.mark.slow
@pytest.mark.parametrize("law", sorted(LAWS))
def test_plugin_experiment_runs_and_resumes_through_the_cli(plugin_env, tmp_path, law):
    listed = subprocess.run([sys.executable, "-c", "from ilcframe.experiment import experiment_names as n; print(n())"],
                            capture_output=True, text=True, check=True, env={**os.environ, **plugin_env}).stdout
    assert "demo_oscillator" in listed and "finger" in listed

    run, straight = tmp_path / "run", tmp_path / "straight"
    args = ["experiment=demo_oscillator", SEARCHPATH, *LAWS[law]]
    p = run_cli([*args, "campaign.n_trials=3", f"hydra.run.dir={run}"], cwd=tmp_path, env=plugin_env)
    assert p.returncode == 0, p.stderr[-2000:]
    first = _trials(run)
    assert [t["k"] for t in first] == [1, 2, 3]
    rms = [t["rms_error_m"] for t in first]
    # it learns: pd_type 12.2 -> 6.8 mm with the shipped gains, norm_optimal 12.2 -> 0.95 mm, constrained
    # (feedforward within +-1.5 N) 12.2 -> 0.92 mm (measured)
    assert rms[2] < (0.8 if law == "pd_type" else 0.2) * rms[0]

    p = run_cli([f"resume={run}", "campaign.n_trials=5"], cwd=tmp_path, env=plugin_env)
    assert "demo_oscillator" not in subprocess.run(  # the test venv itself never had the plugin
        [sys.executable, "-c", "from ilcframe.experiment import experiment_names as n; print(n())"],
        capture_output=True, text=True, check=True).stdout
    assert p.returncode == 0, p.stderr[-2000:]
    trials = _trials(run)
    assert [t["k"] for t in trials] == [1, 2, 3, 4, 5] and trials[:3] == first
    p = run_cli([*args, "campaign.n_trials=5", f"hydra.run.dir={straight}"], cwd=tmp_path, env=plugin_env)
    assert p.returncode == 0, p.stderr[-2000:]
    assert_runs_identical(straight, run, 5)  # resume 3 + 2 == 5 straight, bit for bit


@pytest.mark.slow
def test_plugin_learner_key_of_another_law_is_refused_naming_it(plugin_env, tmp_path):
    p = run_cli(["experiment=demo_oscillator", SEARCHPATH, "learner.name=p_type", f"hydra.run.dir={tmp_path / 'r'}"],
                cwd=tmp_path, env=plugin_env)
    assert p.returncode == 2
    assert "learner.kLD" in p.stderr and "is not a key of learner 'p_type'" in p.stderr


def test_an_experiment_name_nobody_offers_is_a_config_error(tmp_path):
    p = run_cli(["experiment_name=no_such_experiment", "experiment=finger", f"hydra.run.dir={tmp_path / 'r'}"],
                cwd=tmp_path)
    assert p.returncode == 2
    assert "unknown experiment 'no_such_experiment'" in p.stderr and "finger" in p.stderr
