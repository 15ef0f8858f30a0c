"""``python -m ilcframe.plan``: composes conf/plan.yaml, plans, writes the plan files and the three figures;
an infeasible task is reported with the planner's explanation and exit status 2."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from _support import ROOT

from ilcframe.config.store import compose_config
from ilcframe.errors import InfeasiblePlanError
from ilcframe.wholearm.plan_cli import run
from ilcframe.wholearm.planning.plan_file import load_plan
from ilcframe.wholearm.planning.task import load_group


def test_command_writes_plan_and_figures(tmp_path):
    out = tmp_path / "reg"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ilcframe.plan",
            "task=regular_hexagon",
            "planner=fast",
            "planner.search.seed=7",
            f"out_dir={out}",
            f"cache_dir={tmp_path / 'cache'}",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in ("plan.json", "plan.npz", "network.png", "contact_states.png", "torque_range.png"):
        assert (out / name).stat().st_size > 1000, name
    b = load_plan(out / "plan", load_group("rig", "two_finger"), load_group("object", "regular_hexagon"))
    assert b.info["task"]["name"] == "regular_hexagon" and b.info["seed"] == 7
    fast = load_group("planner", "fast")
    assert b.info["planner"]["name"] == "fast"
    assert b.info["planner"]["search"]["max_expansions"] == fast["search"]["max_expansions"] == 600
    assert "control-mode swaps" in proc.stderr + proc.stdout
    # the same plan filed where a campaign with these settings looks for it (one key: plan_cache.cache_stem)
    from ilcframe.experiment import typed_section
    from ilcframe.wholearm.mechanics.layout import ObjectConfig, RigConfig
    from ilcframe.wholearm.planning.config import PlannerConfig, TaskConfig
    from ilcframe.wholearm.planning.plan_cache import cache_stem

    cfg = _compose(["task=regular_hexagon", "planner=fast", "planner.search.seed=7"])
    stem = cache_stem(
        tmp_path / "cache",
        typed_section(cfg.task, TaskConfig, "task"),
        typed_section(cfg.planner, PlannerConfig, "planner"),
        typed_section(load_group("rig", "two_finger"), RigConfig, "rig"),
        typed_section(load_group("object", "regular_hexagon"), ObjectConfig, "object"),
    )
    cached = load_plan(stem)
    assert (cached.plan.theta_v == b.plan.theta_v).all()


def _compose(overrides):
    return compose_config("plan", overrides)


def test_infeasible_task_raises_with_explanation(tmp_path):
    cfg = _compose(
        [
            "task=asym_hexagon",
            "planner=fast",
            "task.goal.tilt_deg=-45",
            "planner.search.max_expansions=15",
            f"out_dir={tmp_path}",
            f"cache_dir={tmp_path / 'cache'}",
            "figures=false",
        ]
    )
    with pytest.raises(InfeasiblePlanError, match="closest subgoal"):
        run(cfg)
    assert not (tmp_path / "plan.json").exists()


def test_overrides_reach_the_rig_and_the_plan_records_them(tmp_path):
    cfg = _compose(
        [
            "task=asym_hexagon",
            "planner=fast",
            "+object_overrides.mass_kg=0.30",
            f"out_dir={tmp_path}",
            f"cache_dir={tmp_path / 'cache'}",
            "figures=false",
        ]
    )
    jpath = run(cfg)
    b = load_plan(jpath, obj={**load_group("object", "asym_hexagon"), "mass_kg": 0.30})
    assert b.info["object_config"]["mass_kg"] == 0.30


def test_a_campaign_runs_the_plan_the_command_filed_and_says_why_it_plans_again(tmp_path, monkeypatch, caplog):
    """The campaign's plan source and ``python -m ilcframe.plan`` share one cache and one key: a campaign with the
    settings the command planned with loads that plan (it does not plan); with another seed it plans, and logs
    the key that differs from the plan the command wrote."""
    import logging

    from ilcframe.experiment import typed_section
    from ilcframe.wholearm.campaign.plan import PlanSourceConfig, plan_reference
    from ilcframe.wholearm.mechanics.layout import ObjectConfig, RigConfig

    monkeypatch.chdir(tmp_path)  # the default out_dir and cache_dir are relative: trials/plans/...
    camp = compose_config("config", ["experiment=wholearm_regular_hexagon", "planner=fast", "planner.search.seed=7"])
    ref_cfg = camp.planner.reference  # the campaign's own trial torques, given to the command as overrides
    run(
        _compose(
            [
                "task=regular_hexagon",
                "planner=fast",
                "planner.search.seed=7",
                "figures=false",
                f"planner.reference.trial1_fraction={ref_cfg.trial1_fraction}",
                f"planner.reference.trial2_fraction={ref_cfg.trial2_fraction}",
            ]
        )
    )
    rig = typed_section(load_group("rig", "two_finger"), RigConfig, "rig")
    obj = typed_section(load_group("object", "regular_hexagon"), ObjectConfig, "object")
    planned = []
    import ilcframe.wholearm.planning.planner as planner_mod

    real = planner_mod.plan_task
    monkeypatch.setattr(planner_mod, "plan_task", lambda *a, **k: planned.append(1) or real(*a, **k))
    ref = plan_reference(camp, PlanSourceConfig(), rig, obj)
    assert planned == [] and "trials/plans/cache/regular_hexagon-" in ref.source
    camp8 = compose_config("config", ["experiment=wholearm_regular_hexagon", "planner=fast", "planner.search.seed=8"])
    with caplog.at_level(logging.INFO, logger="ilcframe.wholearm.campaign.plan"):
        plan_reference(camp8, PlanSourceConfig(), rig, obj)
    assert planned == [1]
    assert "made with other settings (planner.search.seed)" in caplog.text
