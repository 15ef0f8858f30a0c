"""The planner's plan as the learner's :class:`~ilcframe.wholearm.campaign.reference.Reference`.

Where the plan comes from (``reference.plan``):

- ``file: <stem>``: a plan made by ``python -m ilcframe.plan task=...`` (``<stem>.json`` + ``<stem>.npz``), loaded
  with :func:`ilcframe.wholearm.planning.plan_file.load_plan`, which refuses a plan made for another rig or object
  config;
- ``file: null``: planned when the experiment is built, from the composed ``task`` and ``planner`` sections on
  the experiment's ``rig`` and ``object`` (:func:`ilcframe.wholearm.planning.planner.plan_task`, seeded: the same
  configs give the same plan). With a ``cache_dir`` the plan is saved there under a key hashing the task, planner,
  rig and object configs and the planner's source code, so resumed runs and sweep jobs load it instead of planning
  again.

Conversion (Plan field -> Reference field): ``velocity_finger``, ``theta_v`` -> ``theta_V``, ``thetadot_v`` ->
``thetadot_V``, ``tau_trial1`` / ``tau_trial2`` -> ``tau_T_first`` / ``tau_T_second``, ``tau_range`` -> ``tau_lo``,
``tau_hi``, ``manipulation_mode`` -> ``mode`` (both :class:`~ilcframe.wholearm.mechanics.modes.ManipulationMode`
ints), ``object_pose`` -> ``pose_d``; the bundle's ``details["theta"]`` -> ``theta_plan`` (start configuration: its
first row and the first pose), ``info["goal_pose"]`` -> ``goal_pose``.

The constant-torque windows are not a plan field; they are recovered from the plan's own rule (the torque is held at
the dynamic push's constant c in the dynamic part and up to ``dynamic_lead_s`` before it): each run of dynamic
samples whose trial-1 and trial-2 torques are constant, extended backwards over the samples of the same torque
finger that hold the same two constants.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ilcframe.errors import PlanMismatchError
from ilcframe.experiment import typed_section
from ilcframe.wholearm.campaign.reference import Reference, true_runs
from ilcframe.wholearm.mechanics.layout import ObjectConfig, RigConfig
from ilcframe.wholearm.mechanics.modes import ManipulationMode
from ilcframe.wholearm.planning.plan_cache import DEFAULT_CACHE_DIR

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PlanSourceConfig:
    """``file``: a plan file stem (or its .json); null plans the task when the experiment is built.
    ``cache_dir``: where the plans so made are kept (relative to the working directory; null: no cache), the cache
    ``python -m ilcframe.plan`` also files its plans in."""

    file: str | None = None
    cache_dir: str | None = DEFAULT_CACHE_DIR


def constant_windows(V: np.ndarray, mode: np.ndarray, tau1: np.ndarray, tau2: np.ndarray) -> np.ndarray:
    """(N,) bool: the constant-torque windows of a plan (module docstring)."""
    mask = np.zeros(len(V), dtype=bool)
    for run in true_runs(mode == ManipulationMode.DYNAMIC):
        c1, c2 = tau1[run.start], tau2[run.start]
        same = (tau1[run] == c1) & (tau2[run] == c2) & (V[run] == V[run.start])
        if not same.all():
            continue
        start = run.start
        while start > 0 and tau1[start - 1] == c1 and tau2[start - 1] == c2 and V[start - 1] == V[run.start]:
            start -= 1
        mask[start : run.stop] = True
    return mask


def reference_from_bundle(bundle: Any, source: str) -> Reference:
    """Convert a :class:`~ilcframe.wholearm.planning.plan_file.PlanBundle` (module docstring)."""
    p = bundle.plan
    n = len(p.t)
    V = np.asarray(p.velocity_finger, dtype=np.int64)
    mode = np.asarray(p.manipulation_mode, dtype=np.int64)
    tau1, tau2 = np.asarray(p.tau_trial1, float), np.asarray(p.tau_trial2, float)
    theta = bundle.details.get("theta")
    if theta is None:
        raise PlanMismatchError(f"plan {source} has no details['theta'] (planned joint angles); re-plan it")
    theta = np.asarray(theta, dtype=float)
    goal = bundle.info.get("goal_pose")
    goal = np.asarray(p.object_pose[-1] if goal is None else goal, dtype=float)
    return Reference(
        t=np.asarray(p.t, float),
        velocity_finger=V,
        theta_V=np.asarray(p.theta_v, float),
        thetadot_V=np.asarray(p.thetadot_v, float),
        tau_T_first=tau1,
        tau_T_second=tau2,
        tau_lo=np.asarray(p.tau_range, float)[:, 0],
        tau_hi=np.asarray(p.tau_range, float)[:, 1],
        mode=mode,
        constant_torque=constant_windows(V, mode, tau1, tau2),
        pose_d=np.asarray(p.object_pose, float),
        theta_plan=theta.reshape(n, 2),
        theta0=theta[0].copy(),
        pose0=np.asarray(p.object_pose[0], float).copy(),
        goal_pose=goal,
        source=source,
    )


def _section(cfg: DictConfig, key: str) -> Any:
    node = cfg.get(key)
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def plan_reference(cfg: DictConfig, src: PlanSourceConfig, rig: RigConfig, obj: ObjectConfig) -> Reference:
    """The reference of the configured plan (module docstring)."""
    from ilcframe.wholearm.planning.plan_file import load_plan, save_plan

    if src.file:
        bundle = load_plan(src.file, rig, obj)
        return reference_from_bundle(bundle, f"plan file {src.file}")
    from ilcframe.wholearm.planning.config import PlannerConfig, TaskConfig
    from ilcframe.wholearm.planning.plan_cache import PLANS_DIR, cache_stem, why_not_cached
    from ilcframe.wholearm.planning.planner import plan_task

    task = typed_section(_section(cfg, "task"), TaskConfig, "task")
    planner = typed_section(_section(cfg, "planner"), PlannerConfig, "planner")
    if src.cache_dir is None:
        bundle = plan_task(task, planner, dataclasses.asdict(rig), dataclasses.asdict(obj))
        return reference_from_bundle(bundle, f"task {task.name} (planned, seed {planner.search.seed})")
    stem = cache_stem(src.cache_dir, task, planner, rig, obj)
    if stem.with_suffix(".json").is_file():
        bundle = load_plan(stem, rig, obj)
    else:
        why = why_not_cached(Path(PLANS_DIR) / task.name / "plan", task, planner, rig, obj)
        log.info("planning task %s: no plan with these settings in %s%s", task.name, src.cache_dir,
                 f"; {why}" if why else "")
        bundle = plan_task(task, planner, dataclasses.asdict(rig), dataclasses.asdict(obj))
        save_plan(bundle, stem)
        log.info("planned task %s; plan cached in %s", task.name, stem.parent)
    return reference_from_bundle(bundle, f"task {task.name} (seed {planner.search.seed}, {stem})")
