"""A task's mechanics set-up: the rig and object layouts it names, G_init and the goal pose (SPEC §1
"Planner").

Rig and object configs are the options ``rig/<task.rig>`` and ``object/<task.object>`` on Hydra's search path
(the package's ``conf/`` and the user's config directories); a caller may
pass its own (already composed) sections instead, e.g. a Hydra config with overrides. G_init is
:func:`~ilcframe.wholearm.mechanics.grasp.held_configuration` on ``task.initial`` (the object resting on an edge
on the floor, both fingers rotated in from the vertical until they touch it); the goal pose is the object
resting on ``task.goal.rest_edge`` at ``task.goal.x_m``
(:func:`~ilcframe.wholearm.mechanics.grasp.resting_pose`). A grasp with ``grasp: auto`` is placed by the planner
(:mod:`ilcframe.wholearm.planning.grasp_choice`); a fixed G_init whose links overlap, or whose joints are past
their limits, is a ConfigError that suggests it.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ilcframe.config.store import compose_group
from ilcframe.errors import ConfigError
from ilcframe.experiment import typed_section
from ilcframe.wholearm.mechanics.geometry import rot
from ilcframe.wholearm.mechanics.grasp import floor_top, held_configuration, resting_pose
from ilcframe.wholearm.mechanics.layout import (
    FINGERS,
    ObjectConfig,
    ObjectLayout,
    RigConfig,
    RigLayout,
    object_layout,
    rig_layout,
)
from ilcframe.wholearm.planning.config import GoalConfig, TaskConfig
from ilcframe.wholearm.planning.features import join
from ilcframe.wholearm.planning.grasp_choice import NoGraspError, Placement, scan
from ilcframe.wholearm.planning.mechanics import Mechanics

log = logging.getLogger(__name__)


def load_group(group: str, name: str) -> dict[str, Any]:
    """The config of ``<group>/<name>`` composed through Hydra's search path (the package's configs and the
    user's); ConfigError naming the group and its options if there is none."""
    config = compose_group(group, name)
    config.pop("defaults", None)
    return config


@dataclass(frozen=True)
class TaskSetup:
    """Everything phase 1 needs: the typed configs (for hashing), layouts, q_init (5,), V0, goal pose (3,)."""

    task: TaskConfig
    rig_cfg: RigConfig
    obj_cfg: ObjectConfig
    rig: RigLayout
    obj: ObjectLayout
    q_init: np.ndarray
    V0: int
    goal_pose: np.ndarray
    #: the ``x_m`` the planner chose for each grasp set to ``auto`` ("initial" / "goal" -> m)
    chosen_x_m: dict[str, float] = dataclasses.field(default_factory=dict)


def setup_task(task: TaskConfig, rig_section: Any = None, object_section: Any = None) -> TaskSetup:
    """The set-up of ``task``; ``rig_section`` / ``object_section`` default to the configs the task names."""
    rig_cfg = typed_section(rig_section if rig_section is not None else load_group("rig", task.rig), RigConfig, "rig")
    obj_cfg = typed_section(
        object_section if object_section is not None else load_group("object", task.object),
        ObjectConfig,
        "object",
    )
    rig = rig_layout(rig_cfg)
    obj = object_layout(obj_cfg)
    n = len(obj.vertices)
    for key, edge in (
        ("task.initial.rest_edge", task.initial.rest_edge),
        ("task.goal.rest_edge", task.goal.rest_edge),
    ):
        if not 0 <= edge < n:
            raise ConfigError(key, f"{edge} is not an edge of object {obj.name}", f"0..{n - 1}")
    V0 = FINGERS.index(task.initial_velocity_finger)
    mech = Mechanics(rig, obj)
    floor_y = floor_top(rig)
    goal = goal_pose(obj, task.goal, floor_y)
    picked: dict[str, float] = {}
    if task.goal.grasp == "auto":
        at = chosen(
            mech,
            "goal",
            lambda x: goal_pose(obj, dataclasses.replace(task.goal, x_m=x), floor_y),
            task.goal.x_m,
            (0, 1),
        )
        goal, picked["goal"] = at.q[2:5], at.x
    if task.initial.grasp == "auto":
        edge = task.initial.rest_edge
        prefer = picked.get("goal", task.goal.x_m)
        at = chosen(mech, "initial", lambda x: resting_pose(obj, edge, x, floor_y), prefer, (1 - V0,))
        q, picked["initial"] = at.q, at.x
    else:
        theta, pose = held_configuration(rig, obj, task.initial.rest_edge, task.initial.x_m)
        q = join(theta, pose)
        check_fixed_grasp(mech, q)
    q0 = close_contacts(mech, q, V0)
    return TaskSetup(task, rig_cfg, obj_cfg, rig, obj, q0, V0, goal, picked)


def chosen(
    mech: Mechanics, which: str, pose_at: Callable[[float], np.ndarray], prefer: float, torque_fingers: tuple[int, ...]
) -> Placement:
    """The placement nearest ``prefer`` that holds (``grasp: auto`` of ``task.<which>``), or
    InfeasiblePlanError saying what the scan along the floor found."""
    found = scan(mech, pose_at, torque_fingers)
    best = found.nearest(prefer)
    if best is None:
        whom = "the initial torque finger" if which == "initial" else "either finger"
        raise NoGraspError(
            which,
            f"task.{which}.grasp auto: no placement of object {mech.obj.name} on the floor of rig {mech.rig.name} "
            f"holds it in the {which} pose with {whom} ({found.tried} origin positions tried: {found.summary()}); "
            f"the rig cannot hold this {'start' if which == 'initial' else 'goal'}: another rest edge or tilt, a "
            f"larger object or longer links",
        )
    log.info(
        "task.%s.grasp auto: origin x = %.4f m (%d of %d positions hold)", which, best.x, len(found.held), found.tried
    )
    return best


def check_fixed_grasp(mech: Mechanics, q: np.ndarray) -> None:
    """A fixed G_init must be a configuration of the rig: joints inside their limits, the links apart."""
    for f, name in enumerate(FINGERS):
        lim = mech.rig.fingers[f].limits
        if lim is not None and not lim[0] <= q[f] <= lim[1]:
            raise ConfigError(
                "task.initial",
                f"the {name} finger touches the object only at {np.rad2deg(q[f]):.1f} deg, beyond its joint limits "
                f"{np.rad2deg(lim[0]):.0f}..{np.rad2deg(lim[1]):.0f} deg",
                "another x_m / rest_edge, or grasp: auto (the planner places the object where the links hold it)",
            )
    sep = mech.geo.separations(q)["links"]
    if sep <= 0.0:
        raise ConfigError(
            "task.initial",
            f"at x_m = {q[2]:.4f} m both links touch object {mech.obj.name} above it, where they overlap by "
            f"{-sep * 1e3:.1f} mm",
            "another x_m / rest_edge, or grasp: auto (the planner places the object where the links hold it)",
        )


def close_contacts(mech: Mechanics, q: np.ndarray, V: int) -> np.ndarray:
    """q (5,) moved (theta_V fixed) so that the contacts touching within the contact tolerance close exactly:
    ``held_configuration`` leaves a small gap, the planner works on closed contacts."""
    feats = mech.geo.touching(q, mech.rig.mechanics.contact_tol_m)
    p = mech.project(feats, q, V)
    if not p.ok:
        raise ConfigError(
            "task.initial",
            f"the contacts of G_init {[f.label() for f in feats]} cannot all be closed at once",
            "another rest_edge / x_m",
        )
    return p.q


def goal_pose(obj: ObjectLayout, goal: GoalConfig, floor_y: float = 0.0) -> np.ndarray:
    """(3,) pose of G_goal: resting on ``goal.rest_edge`` at ``goal.x_m``, turned by ``goal.tilt_deg`` about
    the edge's first vertex (tilt > 0, CCW) or second vertex (tilt < 0, CW)."""
    pose = resting_pose(obj, goal.rest_edge, goal.x_m, floor_y)
    if goal.tilt_deg == 0.0:
        return pose
    n = len(obj.vertices)
    vertex = goal.rest_edge if goal.tilt_deg > 0 else (goal.rest_edge + 1) % n
    pivot = rot(pose[2]) @ obj.vertices[vertex] + pose[:2]
    a = np.deg2rad(goal.tilt_deg)
    origin = rot(a) @ (pose[:2] - pivot) + pivot
    return np.array([origin[0], origin[1], pose[2] + a])
