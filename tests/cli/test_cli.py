"""The command line as a user runs it: the default campaign, bad inputs, resume messages, sweeps, launchers."""

from __future__ import annotations

import json

import pytest
from _support import ROOT, compose_config, run_cli


def test_default_campaign_is_the_asymmetric_hexagon_whole_arm_campaign():
    cfg = compose_config([])
    assert cfg.experiment_name == "wholearm_asym_hexagon" and cfg.campaign.n_trials == 17


def test_finger_campaign_end_to_end(tmp_path):
    run = tmp_path / "run"
    p = run_cli(["experiment=finger", f"hydra.run.dir={run}"], cwd=ROOT)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1] == str(run.resolve())  # the run dir is the last line
    s = json.loads((run / "summary.json").read_text())
    assert s["experiment"] == "finger" and s["n_trials"] >= 10
    first, last = s["trials"][0]["rms_joint_error_rad"], s["trials"][-1]["rms_joint_error_rad"]
    assert last <= 0.10 * first  # the finger campaign's target, trial 10 <= 10 % of trial 1 (measured ~4 %)
    assert (run / "convergence.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("learner.kLP=-1", "learner.kLP"),
        ("controller.kP=-2", "controller.kP"),
        ("learner.name=foo", "learner.name"),
        ("learner.q_filter.cutoff_hz=100", "learner.q_filter.cutoff_hz"),
        ("campaign.n_trials=0", "campaign.n_trials"),
        ("plant.tau_limit=abc", "plant.tau_limit"),
        ("plant.no_such_key=1", "plant.no_such_key"),
    ],
)
def test_bad_input_names_the_key_and_writes_nothing(tmp_path, override, key):
    run = tmp_path / "run"
    bad = "+plant.no_such_key=1" if "no_such" in override else override
    p = run_cli(["experiment=finger", f"hydra.run.dir={run}", bad], cwd=ROOT)
    assert p.returncode == 2
    assert key in p.stderr and "error:" in p.stderr
    assert "Traceback" not in p.stderr
    assert not run.exists()  # no memory, no run dir left behind


@pytest.mark.parametrize(
    ("args", "listed"),
    [(["experiment=nope"], "finger"), (["experiment=tendon_tap_mppi", "tendon_finger=nope"], "data_note")],
)
def test_unknown_config_options_list_the_available_ones_and_exit_2(tmp_path, args, listed):
    p = run_cli([*args, f"hydra.run.dir={tmp_path / 'r'}"], cwd=ROOT)
    assert p.returncode == 2 and listed in p.stderr and "Traceback" not in p.stderr  # 2: bad input (1 = diverged)
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_resume_errors_are_clear(tmp_path):
    p = run_cli([f"resume={tmp_path / 'missing'}"], cwd=ROOT)
    assert p.returncode == 2 and "not a directory" in p.stderr
    run = tmp_path / "run"
    assert run_cli(["experiment=finger", f"hydra.run.dir={run}", "campaign.n_trials=2"], cwd=ROOT).returncode == 0
    p = run_cli([f"resume={run}", "learner.kLP=0.2"], cwd=ROOT)
    assert p.returncode == 2 and "learner.kLP: 1.0 -> 0.2" in p.stderr
    p = run_cli([f"resume={run}", "campaign.n_trials=3", "campaign.progress=false"], cwd=ROOT)
    assert p.returncode == 0, p.stderr
    assert len((run / "ledger.jsonl").read_text().splitlines()) == 3
    assert p.stdout.strip().splitlines()[-1] == str(run.resolve())
    p = run_cli([f"report={run}"], cwd=ROOT)
    assert p.returncode == 0 and "rms_joint_error_rad" in p.stdout and len(p.stdout.splitlines()) >= 5


@pytest.mark.slow
def test_joblib_sweep_runs_one_resumable_run_dir_per_job(tmp_path):
    sweep = tmp_path / "sweep"
    p = run_cli(["-m", "experiment=finger", "learner.kLP=0.5,1.0", "hydra/launcher=joblib", f"hydra.sweep.dir={sweep}",
                 "campaign.n_trials=3", "campaign.progress=false"], cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    for job in ("0", "1"):
        assert len((sweep / job / "ledger.jsonl").read_text().splitlines()) == 3
        assert (sweep / job / "run.json").exists()
    kLPs = {json.loads((sweep / j / "run.json").read_text())["config_hash"] for j in ("0", "1")}
    assert len(kLPs) == 2  # different experiments, different hashes


@pytest.mark.parametrize(("launcher", "target"), [
    ("slurm", "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"),
    ("local_parallel", "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher"),
])
def test_shipped_launcher_configs_compose(launcher, target):
    cfg = compose_config([f"hydra/launcher={launcher}"], return_hydra_config=True)
    assert cfg.hydra.launcher._target_ == target
    if launcher == "slurm":
        assert cfg.hydra.launcher.timeout_min > 0 and cfg.hydra.launcher.cpus_per_task == 1


def test_config_composes_with_overrides():
    cfg = compose_config(["experiment=finger", "learner.kLP=0.2", "campaign.n_trials=40"])
    assert cfg.experiment_name == "finger" and cfg.learner.kLP == 0.2 and cfg.campaign.n_trials == 40
