"""Shared fixtures of the planner tests: the two tasks, their model, one plan each (made once a session)."""

from __future__ import annotations

import numpy as np
import pytest

from ilcframe.experiment import typed_section
from ilcframe.wholearm.planning.config import PlannerConfig, TaskConfig
from ilcframe.wholearm.planning.mechanics import Mechanics
from ilcframe.wholearm.planning.planner import plan_task
from ilcframe.wholearm.planning.task import load_group, setup_task

TASKS = ("asym_hexagon", "regular_hexagon")


def task_config(name: str) -> TaskConfig:
    return typed_section(load_group("task", name), TaskConfig, "task")


def fast_planner(seed: int = 0) -> PlannerConfig:
    """conf/planner/fast.yaml (reduced budgets) with ``seed``."""
    from omegaconf import OmegaConf

    raw = OmegaConf.merge(
        load_group("planner", "default"), load_group("planner", "fast"), {"search": {"seed": seed}}
    )
    return typed_section(raw, PlannerConfig, "planner")


@pytest.fixture(scope="session")
def make_planner():
    """fast_planner(seed): the reduced planner config."""
    return fast_planner


@pytest.fixture(scope="session")
def make_task():
    """task_config(name): a conf/task config."""
    return task_config


@pytest.fixture(scope="session")
def setups():
    return {name: setup_task(task_config(name)) for name in TASKS}


@pytest.fixture(scope="session")
def asym_mech(setups) -> Mechanics:
    s = setups["asym_hexagon"]
    return Mechanics(s.rig, s.obj)


@pytest.fixture(scope="session")
def plans():
    """One plan per task (seed 0, the fast planner config)."""
    return {name: plan_task(task_config(name), fast_planner(0)) for name in TASKS}


@pytest.fixture(scope="session")
def dynamic_plan():
    """An asymmetric-hexagon plan whose path has a simulated dynamic push: the first of seeds 4..23 that gives
    one with a push-friendly search (goal bias 0.1, simulated transitions 80 % of the other expansions)."""
    import dataclasses

    for seed in range(4, 24):
        cfg = fast_planner(seed)
        search = dataclasses.replace(cfg.search, goal_bias=0.1, sim_probability=0.8, max_time_s=120.0)
        b = plan_task(task_config("asym_hexagon"), dataclasses.replace(cfg, search=search))
        if "dynamic" in set(b.plan.mode_names()):
            return b
    pytest.fail("no plan with a dynamic push among seeds 4..23")


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)
