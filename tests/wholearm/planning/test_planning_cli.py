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
            "figures=false",
        ]
    )
    jpath = run(cfg)
    b = load_plan(jpath, obj={**load_group("object", "asym_hexagon"), "mass_kg": 0.30})
    assert b.info["object_config"]["mass_kg"] == 0.30
