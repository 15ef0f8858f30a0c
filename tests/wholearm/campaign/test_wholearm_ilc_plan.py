"""The whole-arm campaigns on the planner's plans: config composition, plan -> reference conversion, the plan cache,
refusal of a plan made for another object, and trial 1 on the real plan missing the goal.

Reference values: the plan's own arrays (conversion is exact), the paper's parameters for the asymmetric campaign
(17 trials, kLP = 0.5, kLD = 1.0, kLT = 0.13, T = 6.01 s), the task's goal tolerance.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _support import compose_config

from ilcframe.errors import PlanMismatchError
from ilcframe.experiment import build_experiment, experiment_names
from ilcframe.runner.seeding import trial_rng
from ilcframe.wholearm.campaign.plan import constant_windows
from ilcframe.wholearm.mechanics.modes import ManipulationMode


@pytest.fixture(scope="module")
def plan_cfg(tmp_path_factory):
    cache = tmp_path_factory.mktemp("plans")
    return lambda *extra: compose_config(
        ["experiment=wholearm_asym_hexagon", "campaign.progress=false", f"reference.plan.cache_dir={cache}", *extra]
    )


def test_campaign_configs_compose_with_the_papers_parameters():
    assert {"wholearm_asym_hexagon", "wholearm_regular_hexagon"} <= set(experiment_names())
    cfg = compose_config(["experiment=wholearm_asym_hexagon"], return_hydra_config=True)
    assert cfg.campaign.n_trials == 17
    assert (cfg.learner.kLP, cfg.learner.kLD, cfg.learner.kLT) == (0.5, 1.0, 0.13)
    assert cfg.task.duration_s == pytest.approx(6.01) and cfg.object.name == "asym_hexagon"
    assert "joblib" in cfg.hydra.launcher._target_.lower()  # -m sweeps run in parallel
    basic = compose_config(["experiment=wholearm_asym_hexagon", "hydra/launcher=basic"], return_hydra_config=True)
    assert "basic" in basic.hydra.launcher._target_.lower()  # the command line still chooses
    reg = compose_config(["experiment=wholearm_regular_hexagon"])
    assert reg.object.name == "regular_hexagon" and reg.task.name == "regular_hexagon"


def test_constant_windows_follow_the_plans_rule():
    # dynamic samples 10..14 hold c = 1.2 (trial 2: 1.25); the lead 6..9 holds the same constants, 5 does not
    n = 20
    V = np.zeros(n, dtype=int)
    mode = np.full(n, ManipulationMode.QUASI_STATIC)
    mode[10:15] = ManipulationMode.DYNAMIC
    tau1, tau2 = np.linspace(0, 1, n), np.linspace(0, 1, n) - 0.1
    tau1[6:15], tau2[6:15] = 1.2, 1.25
    np.testing.assert_array_equal(np.flatnonzero(constant_windows(V, mode, tau1, tau2)), np.arange(6, 15))
    # a dynamic run whose torque is not constant is not a window; neither is one across a role switch
    tau1[12] = 1.3
    assert not constant_windows(V, mode, tau1, tau2).any()


def test_plan_becomes_the_reference(plan_cfg):
    from ilcframe.wholearm.planning.plan_file import load_plan

    exp = build_experiment(plan_cfg())
    ref = exp.ref
    stem = ref.source.split(", ")[-1].rstrip(")")
    bundle = load_plan(stem)
    p = bundle.plan
    np.testing.assert_array_equal(ref.theta_V, p.theta_v)
    np.testing.assert_array_equal(ref.velocity_finger, p.velocity_finger)
    np.testing.assert_array_equal(ref.tau_T_first, p.tau_trial1)
    np.testing.assert_array_equal(np.c_[ref.tau_lo, ref.tau_hi], p.tau_range)
    np.testing.assert_array_equal(ref.pose_d, p.object_pose)
    np.testing.assert_array_equal(ref.switch_times, p.switch_times)
    np.testing.assert_array_equal(ref.theta0, bundle.details["theta"][0])
    assert len(ref.switch_times) >= 1 and ref.t[-1] == pytest.approx(6.01)
    # the campaign's trial torques: trial 2 pushes harder than trial 1 where the range allows
    assert np.all(ref.tau_T_first != ref.tau_T_second)


class Planned(Exception):
    """Raised by the stand-in planner: the build asked for a plan."""


def test_the_plan_cache_hits_on_its_key_and_misses_when_the_key_changes(plan_cfg, monkeypatch):
    from ilcframe.wholearm.planning import planner

    exp = build_experiment(plan_cfg())  # planned once into the module's cache (by this test or an earlier one)
    stem = Path(exp.ref.source.split(", ")[-1].rstrip(")"))
    assert stem.with_suffix(".json").is_file() and len(list(stem.parent.parent.iterdir())) == 1
    calls = []

    def no_planning(task, cfg, rig, obj):
        calls.append((task, cfg))
        raise Planned

    monkeypatch.setattr(planner, "plan_task", no_planning)
    # a hit: the same configs, or a change outside the plan's key (the learner, the campaign), load the cached
    # plan without calling the planner, and give the same reference bit for bit
    for extra in ([], ["learner.kLP=0.6", "campaign.n_trials=3"]):
        again = build_experiment(plan_cfg(*extra))
        assert calls == [] and again.ref.source == exp.ref.source, extra
        assert again.learner.digest.tobytes() == exp.learner.digest.tobytes()
    # a miss: a value inside the key (the planner's seed, a goal tolerance of the task) plans again
    with pytest.raises(Planned):
        build_experiment(plan_cfg("planner.search.seed=1"))
    with pytest.raises(Planned):
        build_experiment(plan_cfg("task.goal.tol_position_m=0.004"))
    assert [(c[1].search.seed, c[0].goal.tol_position_m) for c in calls] == [(1, 0.005), (0, 0.004)]


def test_plan_made_for_another_object_is_refused(plan_cfg):
    exp = build_experiment(plan_cfg())
    stem = exp.ref.source.split(", ")[-1].rstrip(")")
    with pytest.raises(PlanMismatchError, match="mass_kg"):
        build_experiment(plan_cfg(f"reference.plan.file={stem}", "object.mass_kg=0.4"))


def test_trial_one_on_the_plan_misses_the_goal(plan_cfg):
    # the default mismatch (25 % heavier object, 85 % torque constants): the planned trial-1 push no longer holds the
    # tilted object, it falls back onto its resting edge: > 5 deg from the goal orientation (measured 13 deg),
    # while the velocity finger still completes its motion (no fault)
    exp = build_experiment(plan_cfg())
    rec = exp.run_trial(exp.learner.initial(), 1, trial_rng(0, 1))
    assert rec.status == "ok" and rec.metrics["reached_goal"] == 0.0
    assert rec.metrics["final_orientation_error_rad"] > np.deg2rad(5.0)
