"""The contact-state planner end to end: phase 1 (network), control modes, phase 2 (references), the plan.

    setup = setup_task(task)                    G_init, G_goal pose, layouts (ilcframe.wholearm.planning.task)
    network = SubgoalSearch(...).run(...)       phase 1 (ilcframe.wholearm.planning.subgoals)
    path = shortcut(network.path(), ...)        detours on one contact family cut (ilcframe.wholearm.planning.shortcut)
    sequence = build_sequence(path)             runs of one velocity finger (ilcframe.wholearm.planning.sequence)
    samples = ReferenceBuilder(...).build(...)  phase 2 on the grid (ilcframe.wholearm.planning.references)
    modes, tau_1, tau_2 = assign_modes(...)     manipulation modes, trial-1/2 torques
    (ilcframe.wholearm.planning.manipulation_modes)

:func:`plan_task` returns a :class:`~ilcframe.wholearm.planning.plan_file.PlanBundle`; ``python -m ilcframe.plan``
saves it with its figures.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from typing import Any

import numpy as np

from ilcframe.config.validate_only import expensive_stage
from ilcframe.errors import ConfigError, InfeasiblePlanError
from ilcframe.wholearm.mechanics.layout import FINGERS, ObjectConfig, RigConfig
from ilcframe.wholearm.planning.config import PLANNER_ONLY_TIE_BREAKS, PlannerConfig, TaskConfig
from ilcframe.wholearm.planning.dynamic import SimMotion
from ilcframe.wholearm.planning.goal import GoalTest
from ilcframe.wholearm.planning.manipulation_modes import assign_modes
from ilcframe.wholearm.planning.mechanics import Mechanics
from ilcframe.wholearm.planning.motion import Follower
from ilcframe.wholearm.planning.network import Network, Subgoal
from ilcframe.wholearm.planning.plan_file import Plan, PlanBundle, config_dict, config_hash, feature_row
from ilcframe.wholearm.planning.references import ReferenceBuilder, Samples, schedule, schedule_problem
from ilcframe.wholearm.planning.sequence import Sequence, build_sequence
from ilcframe.wholearm.planning.shortcut import shortcut
from ilcframe.wholearm.planning.subgoals import SubgoalSearch, motion_settings
from ilcframe.wholearm.planning.task import TaskSetup, setup_task

log = logging.getLogger(__name__)
#: ``details["kind_code"]`` indexes this: how each sample was made (hold, quintic, simulated push / release)
PIECE_KINDS = ("hold", "quasi-static", "dynamic", "caging")


def mechanics_for(setup: TaskSetup, cfg: PlannerConfig) -> Mechanics:
    """The planner's model; the planner's own tie-break "search" uses "keep" inside it."""
    tie = "keep" if cfg.search.tie_break in PLANNER_ONLY_TIE_BREAKS else cfg.search.tie_break
    return Mechanics(setup.rig, setup.obj, tie_break=tie)


def search(setup: TaskSetup, cfg: PlannerConfig, mech: Mechanics | None = None) -> Network:
    """Phase 1 for the task (raises InfeasiblePlanError without a plan)."""
    mech = mech or mechanics_for(setup, cfg)
    g = setup.task.goal
    goal = GoalTest(setup.goal_pose, g.tol_position_m, np.deg2rad(g.tol_orientation_deg))
    if goal(setup.q_init) <= 1.0 and g.min_swaps == 0:
        raise ConfigError(
            "task.goal",
            "G_init already lies within the goal tolerance: there is nothing to plan",
            "a goal pose outside tol_position_m / tol_orientation_deg of the start",
        )
    follower = Follower(mech, motion_settings(cfg.search))

    def fits(path: list[Subgoal]) -> str | None:  # a goal subgoal whose plan cannot fit the task is no goal
        seq = build_sequence(shortcut(path, follower), setup.V0, cfg.reference.object_rotation_weight)
        return schedule_problem(seq, setup.task.duration_s, setup.task.dt_s, cfg.reference)

    s = SubgoalSearch(
        mech,
        cfg.search,
        goal,
        g.min_swaps,
        dt=setup.task.dt_s,
        hold_s=cfg.reference.hold_after_switch_s,
        accept=fits,
    )
    expensive_stage("the whole-arm planner's search")  # every check is behind us (validation-only builds stop)
    return s.run(setup.q_init, setup.V0)


def plan_task(
    task: TaskConfig, cfg: PlannerConfig, rig_section: Any = None, object_section: Any = None
) -> PlanBundle:
    """Plan ``task`` with ``cfg`` (rig / object sections default to the configs the task names)."""
    t0 = time.perf_counter()
    setup = setup_task(task, rig_section, object_section)
    mech = mechanics_for(setup, cfg)
    try:
        net = search(setup, cfg, mech)
    except InfeasiblePlanError as e:
        report = getattr(e, "report", None)
        if report is not None:
            e.info = failure_info(setup, cfg, report)
        raise
    path = shortcut(net.path(), Follower(mech, motion_settings(cfg.search)))
    seq = build_sequence(path, setup.V0, cfg.reference.object_rotation_weight)
    pieces = schedule(seq, task.duration_s, task.dt_s, cfg.reference)
    smp = ReferenceBuilder(mech, seq, task.dt_s).build(pieces)
    mode, tau1, tau2 = assign_modes(mech, seq, smp, cfg.reference)
    plan = make_plan(smp, mode, tau1, tau2)
    info = plan_info(setup, cfg, net, seq, smp, time.perf_counter() - t0)
    details = {
        "theta": smp.q[:, :2].copy(),
        "qdot": smp.qdot,
        "edge": smp.edge,
        "kind_code": np.array([PIECE_KINDS.index(k) for k in smp.kind], dtype=np.int8),
        "subgoal_time": smp.subgoal_time,
        "subgoal_q": np.array([s.q for s in seq.path]),
    }
    log.info(
        "plan for task %s: %d subgoals on the path, %d control-mode swaps", task.name, len(seq.path), seq.n_swaps
    )
    return PlanBundle(plan, info, details)


def make_plan(smp: Samples, mode: np.ndarray, tau1: np.ndarray, tau2: np.ndarray) -> Plan:
    V = smp.V.astype(np.int8)
    swaps = np.flatnonzero(np.diff(V) != 0) + 1  # the first sample of each new velocity finger
    return Plan(
        t=smp.t,
        velocity_finger=V,
        theta_v=smp.theta_v,
        thetadot_v=smp.thetadot_v,
        tau_trial1=tau1,
        tau_trial2=tau2,
        tau_range=smp.tau_range,
        manipulation_mode=mode.astype(np.int8),
        object_pose=smp.q[:, 2:5].copy(),
        switch_times=smp.t[swaps],
    )


def _network_rows(subgoals: list[Subgoal]) -> list[dict[str, Any]]:
    return [
        {"parent": s.parent, "q": s.q.tolist(), "event": s.event, "velocity_finger": s.velocity_finger}
        for s in subgoals
    ]


def _config_info(setup: TaskSetup, cfg: PlannerConfig) -> dict[str, Any]:
    """What a plan and a failed search record of their task, planner, rig and object."""
    return {
        "task": dataclasses.asdict(setup.task),
        "planner": dataclasses.asdict(cfg),
        "rig_name": setup.rig.name,
        "object_name": setup.obj.name,
        "rig_config": config_dict(setup.rig_cfg, RigConfig),
        "object_config": config_dict(setup.obj_cfg, ObjectConfig),
        "rig_hash": config_hash(setup.rig_cfg, RigConfig),
        "object_hash": config_hash(setup.obj_cfg, ObjectConfig),
        "seed": cfg.search.seed,
        "goal_pose": setup.goal_pose.tolist(),
        "chosen_x_m": dict(setup.chosen_x_m),
        "initial_velocity_finger": FINGERS[setup.V0],
    }


def failure_info(setup: TaskSetup, cfg: PlannerConfig, report: dict[str, Any]) -> dict[str, Any]:
    """``plan_failed.json``: the configs, the diagnosis, the network and the path to the closest subgoal (as
    ``subgoals``, the rows the plan figures draw)."""
    path = report["path_to_closest"]
    return {
        **_config_info(setup, cfg),
        "failed": True,
        "message": report["message"],
        "why": report["why"],
        "closest": report["closest"],
        "nearest": report["nearest"],
        "search": report["search"],
        "subgoals": [
            {
                "network_index": s.index,
                "event": s.event,
                "velocity_finger": FINGERS[s.velocity_finger],
                "q": s.q.tolist(),
                "goal_distance": s.goal_distance,
                "contacts": [f.label() for f in s.touching],
                "touching_features": [feature_row(f) for f in s.touching],
            }
            for s in path
        ],
        "network": _network_rows(report["network"]),
    }


def plan_info(
    setup: TaskSetup, cfg: PlannerConfig, net: Network, seq: Sequence, smp: Samples, elapsed: float
) -> dict[str, Any]:
    """The JSON metadata of a plan."""
    subgoals = []
    for k, s in enumerate(seq.path):
        m = s.motion
        entry = {
            "network_index": s.index,
            "event": s.event,
            "velocity_finger": FINGERS[s.velocity_finger],
            "q": s.q.tolist(),
            "time_s": float(smp.subgoal_time[k]),
            "contacts": [f.label() for f in s.touching],
            "contact_state": [list(map(str, key)) for key in s.state],
            "touching_features": [feature_row(f) for f in s.touching],
            "kept_features": [] if m is None or isinstance(m, SimMotion) else [feature_row(f) for f in m.S],
        }
        if m is not None:
            entry["motion"] = (
                {"kind": m.event, "tau_Nm": m.action.tau, "duration_s": m.duration}
                if isinstance(m, SimMotion)
                else {"kind": m.kept.kind, "kept": [f.label() for f in m.S], "tau_Nm": m.kept.tau}
            )
        subgoals.append(entry)
    return {
        **_config_info(setup, cfg),
        "subgoals": subgoals,
        "swap_subgoals": seq.swap_subgoals(),
        "n_swaps": seq.n_swaps,
        "search": net.stats(),
        "network": _network_rows(net.subgoals),
        "planning_time_s": elapsed,
    }
