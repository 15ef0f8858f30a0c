"""``goal.min_swaps``, the control-mode swaps a task asks for, and its deprecated name ``goal.min_mode_switches``:
the old key is still read (with a FutureWarning naming both keys, its value used) from command-line overrides and
from a user's task file, the two keys set to different values are refused, and plan files that use the old names
load under the new ones."""

from __future__ import annotations

import json
import warnings

import pytest

from ilcframe.config.store import compose_config
from ilcframe.errors import ConfigError, PlanMismatchError
from ilcframe.experiment import typed_section
from ilcframe.wholearm.mechanics.layout import ObjectConfig, RigConfig
from ilcframe.wholearm.planning.config import PlannerConfig, TaskConfig
from ilcframe.wholearm.planning.plan_cache import cache_key
from ilcframe.wholearm.planning.plan_file import load_plan, save_plan
from ilcframe.wholearm.planning.task import load_group

DEPRECATED = r"goal\.min_mode_switches.*goal\.min_swaps"


def _task(overrides: list[str]) -> TaskConfig:
    cfg = compose_config("plan", ["task=regular_hexagon", *overrides])
    return typed_section(cfg.task, TaskConfig, "task")


def test_min_swaps_is_the_key_and_its_default_is_zero():
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message=".*min_mode_switches")  # the task files use the new key
        assert _task([]).goal.min_swaps == 1
        assert _task(["task.goal.min_swaps=3"]).goal.min_swaps == 3
        assert typed_section({}, TaskConfig, "task").goal.min_swaps == 0
    with pytest.raises(ConfigError, match=r"task\.goal\.min_swaps"):
        _task(["task.goal.min_swaps=-1"])


def test_the_deprecated_key_on_the_command_line_is_used_with_a_warning():
    # regular_hexagon.yaml sets goal.min_swaps: 1, so the old key may repeat that value, or replace it once the
    # new key is cleared
    with pytest.warns(FutureWarning, match=DEPRECATED):
        task = _task(["task.goal.min_mode_switches=1"])
    assert task.goal.min_swaps == 1 and task.goal.min_mode_switches is None
    with pytest.warns(FutureWarning, match=DEPRECATED):
        task = _task(["task.goal.min_mode_switches=2", "task.goal.min_swaps=null"])
    assert task.goal.min_swaps == 2 and task.goal.min_mode_switches is None


def test_the_deprecated_key_in_a_users_task_file_is_used_with_a_warning(tmp_path):
    (tmp_path / "task").mkdir()
    (tmp_path / "task" / "old_tilt.yaml").write_text(
        "defaults:\n  - /schema/wholearm@_here_: task\n  - _self_\n"
        "name: old_tilt\nobject: regular_hexagon\ngoal:\n  x_m: 0.01\n  tilt_deg: -10.0\n  min_mode_switches: 1\n"
    )
    cfg = compose_config("plan", ["task=old_tilt", f"hydra.searchpath=[file://{tmp_path}]"])
    with pytest.warns(FutureWarning, match=DEPRECATED):
        task = typed_section(cfg.task, TaskConfig, "task")
    assert task.name == "old_tilt" and task.goal.min_swaps == 1 and task.goal.tilt_deg == -10.0


@pytest.mark.parametrize(
    "overrides",
    [
        ["task.goal.min_mode_switches=1", "task.goal.min_swaps=0"],
        ["task.goal.min_mode_switches=1", "task.goal.min_swaps=2"],
        ["task.goal.min_mode_switches=3"],  # against the task file's goal.min_swaps: 1
    ],
)
def test_both_keys_with_different_values_are_refused(overrides):
    with pytest.raises(ConfigError, match=r"task\.goal\.min_mode_switches.*goal\.min_swaps") as e:
        _task(overrides)
    assert "different values" in str(e.value) and "override goal.min_swaps instead" in str(e.value)


def test_the_plan_cache_key_does_not_depend_on_the_spelling():
    planner = typed_section(load_group("planner", "fast"), PlannerConfig, "planner")
    rig = typed_section(load_group("rig", "two_finger"), RigConfig, "rig")
    obj = typed_section(load_group("object", "regular_hexagon"), ObjectConfig, "object")
    with pytest.warns(FutureWarning):
        old = _task(["task.goal.min_mode_switches=1"])
    assert cache_key(old, planner, rig, obj) == cache_key(_task([]), planner, rig, obj)


def test_a_plan_file_with_the_old_names_loads_under_the_new_ones(plans, tmp_path):
    b = plans["asym_hexagon"]
    jpath, _ = save_plan(b, tmp_path / "p")
    info = json.loads(jpath.read_text())
    info["n_switches"] = info.pop("n_swaps")
    info["switch_subgoals"] = info.pop("swap_subgoals")
    goal = info["task"]["goal"]
    goal["min_mode_switches"] = goal.pop("min_swaps")
    jpath.write_text(json.dumps(info))
    c = load_plan(tmp_path / "p")
    assert c.info["n_swaps"] == b.info["n_swaps"] >= 1
    assert c.info["swap_subgoals"] == b.info["swap_subgoals"]
    assert c.info["task"]["goal"]["min_swaps"] == 1 and "min_mode_switches" not in c.info["task"]["goal"]
    assert "n_switches" not in c.info


def test_a_plan_file_numbering_the_modes_otherwise_is_refused(plans, tmp_path):
    jpath, _ = save_plan(plans["asym_hexagon"], tmp_path / "p")
    info = json.loads(jpath.read_text())
    info["mode_names"] = ["dynamic", "quasi-static", "caging"]
    jpath.write_text(json.dumps(info))
    with pytest.raises(PlanMismatchError, match="re-plan"):
        load_plan(tmp_path / "p")
