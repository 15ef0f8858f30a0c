"""Config schemas of the contact-state planner: the task (``conf/task/*.yaml``) and the planner
(``conf/planner/*.yaml``), converted with :func:`ilcframe.experiment.typed_section`.

Angles in the configs are in degrees and say so in their names; everything is converted to radians at use.
A *grasp* here is the object resting on one of its edges on the floor at a given x, both fingers rotated in
from the vertical until they touch it (:func:`ilcframe.wholearm.mechanics.grasp.held_configuration`).
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field

from ilcframe.config.sections import ranged
from ilcframe.experiment import check
from ilcframe.wholearm.mechanics.layout import FINGERS
from ilcframe.wholearm.mechanics.modes import TIE_BREAKS

#: the planner's own tie-break: "search" (on a tie the planner draws either finger)
PLANNER_ONLY_TIE_BREAKS = ("search",)
#: tie-break strategies of eqs. 4-5 the planner accepts: the mechanics module's and the planner's own
PLANNER_TIE_BREAKS = (*TIE_BREAKS, *PLANNER_ONLY_TIE_BREAKS)
#: how phase 1 picks the subgoal of a uniform expansion
SELECTIONS = ("subgoal", "cell")


#: how a task's grasp is placed: "fixed" (at ``x_m``) or "auto" (where the links hold the object, chosen by the
#: planner: :mod:`ilcframe.wholearm.planning.grasp_choice`)
GRASPS = ("fixed", "auto")


@dataclass(frozen=True)
class GraspConfig:
    """The object resting on ``rest_edge`` (edge i: vertex i to i+1), its frame origin at x = ``x_m``; with
    ``grasp: auto`` the planner picks the origin x instead (where both links touch it, apart, within their
    joint limits, and a torque holds it), nearest the goal's x for G_init and nearest ``x_m`` for G_goal."""

    rest_edge: int = 4
    x_m: float = 0.0
    grasp: str = "fixed"

    def __post_init__(self) -> None:
        check(self.grasp in GRASPS, "grasp", repr(self.grasp), ", ".join(GRASPS))


@dataclass(frozen=True)
class GoalConfig(GraspConfig):
    """G_goal: the object resting on ``rest_edge`` at ``x_m``, then turned by ``tilt_deg`` about one end of
    that edge (CCW > 0 about the edge's first vertex, CW < 0 about its second: the vertex that stays on the
    floor), within tolerances; optionally a minimum number of control-mode swaps on the way.

    ``min_mode_switches`` is the deprecated name of ``min_swaps``, read for one release: its value becomes
    ``min_swaps`` (and ``min_mode_switches`` None) with a ``FutureWarning``; the two set to different values are
    a ConfigError. :class:`TaskConfig` turns a ``min_swaps`` left null into 0."""

    tilt_deg: float = 0.0
    tol_position_m: float = 0.005
    tol_orientation_deg: float = 2.0
    #: the path must swap the fingers' control modes at least this often (the task's learning needs a swap);
    #: null (the default): none required, unless the deprecated ``min_mode_switches`` is set
    min_swaps: int | None = None
    #: deprecated name of ``min_swaps``; removed in the next release
    min_mode_switches: int | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self.tol_position_m > 0, "tol_position_m", f"must be > 0, got {self.tol_position_m}")
        check(
            self.tol_orientation_deg > 0,
            "tol_orientation_deg",
            f"must be > 0, got {self.tol_orientation_deg}",
        )
        if self.min_mode_switches is not None:
            check(
                self.min_swaps is None or self.min_swaps == self.min_mode_switches,
                "min_mode_switches",
                f"is the deprecated name of goal.min_swaps, and the two are set to different values "
                f"({self.min_mode_switches} and {self.min_swaps}; the task file may set goal.min_swaps)",
                "goal.min_swaps alone: set or override goal.min_swaps instead",
            )
            warnings.warn(
                f"task config key goal.min_mode_switches is deprecated: rename it to goal.min_swaps (read as "
                f"goal.min_swaps = {self.min_mode_switches})",
                FutureWarning,
                stacklevel=1,  # the config key is the user's, no caller's line: point here
            )
            object.__setattr__(self, "min_swaps", self.min_mode_switches)
            object.__setattr__(self, "min_mode_switches", None)
        check(self.min_swaps is None or self.min_swaps >= 0, "min_swaps", f"must be >= 0, got {self.min_swaps}")
        check(-90 < self.tilt_deg < 90, "tilt_deg", f"must be in (-90, 90), got {self.tilt_deg}")


@dataclass(frozen=True)
class TaskConfig:
    """A manipulation task: rig and object config names, G_init, G_goal, the time grid of the references."""

    name: str = "task"
    rig: str = "two_finger"
    object: str = "asym_hexagon"
    initial: GraspConfig = field(default_factory=GraspConfig)
    goal: GoalConfig = field(default_factory=GoalConfig)
    #: the velocity-controlled finger at G_init (the paper: left)
    initial_velocity_finger: str = "left"
    duration_s: float = 6.01
    dt_s: float = 0.01

    def __post_init__(self) -> None:
        if self.goal.min_swaps is None:
            object.__setattr__(self, "goal", dataclasses.replace(self.goal, min_swaps=0))
        check(
            self.initial_velocity_finger in FINGERS,
            "initial_velocity_finger",
            repr(self.initial_velocity_finger),
            ", ".join(FINGERS),
        )
        check(self.duration_s > 0, "duration_s", f"must be > 0, got {self.duration_s}")
        check(0 < self.dt_s < self.duration_s, "dt_s", f"must be in (0, duration_s), got {self.dt_s}")


@dataclass(frozen=True)
class MultiSwapConfig:
    """The search of a task asking for at least ``min_swaps`` control-mode swaps: ``ties`` replaces
    :attr:`SearchConfig.tie_break` and ``restart_every`` :attr:`SearchConfig.restart_subgoals` (docs/planner.md
    "Multi-swap tasks": measured, they plan the three-swap asymmetric roll for 36 of 40 seeds, and cost the
    one-swap regular roll up to half of its seeds)."""

    min_swaps: int = 2
    ties: str = "search"
    restart_every: int | None = 100

    def __post_init__(self) -> None:
        check(self.min_swaps >= 1, "min_swaps", f"must be >= 1, got {self.min_swaps}")
        check(self.ties in PLANNER_TIE_BREAKS, "ties", repr(self.ties), ", ".join(PLANNER_TIE_BREAKS))
        check(
            self.restart_every is None or self.restart_every >= 2,
            "restart_every",
            f"must be null or >= 2, got {self.restart_every}",
        )


@dataclass(frozen=True)
class SearchConfig:
    """Phase 1: the randomized subgoal network (seeded, budgeted)."""

    seed: int = ranged(0, ge=0)
    max_subgoals: int = 400
    max_expansions: int = 3000
    max_time_s: float = 30.0
    #: theta_V step of a motion and the bisection tolerance of its events
    step_deg: float = 0.5
    event_tol_deg: float = 1e-4
    #: random travel of one motion, uniform in [min, max]
    travel_min_deg: float = 2.0
    travel_max_deg: float = 40.0
    #: probability of expanding the subgoal nearest the goal instead of a uniformly drawn one
    goal_bias: float = 0.2
    #: the goal-biased pool ranks a subgoal by its goal distance + this x the control-mode swaps it still lacks
    #: (``goal.min_swaps``): with 0, subgoals at the goal pose with too few swaps fill the pool
    swap_weight: float = 0.0
    #: how a uniform expansion picks its subgoal: "subgoal" (every subgoal alike) or "cell" (a cell of the object
    #: pose grid alike, then a subgoal in it, so that dense clusters do not take most of the expansions)
    selection: str = "cell"
    #: the cells of ``selection: cell``: object x and y in steps of ``cell_mm``, orientation of ``cell_deg``
    cell_mm: float = 20.0
    cell_deg: float = 20.0
    #: every new subgoal where gravity alone would turn the object toward the goal orientation (one
    #: environment vertex) gets one simulated caging release at once
    eager_caging: bool = True
    #: start a fresh tree from G_init (its own random stream) whenever the tree holds this many subgoals without
    #: a goal; the budgets count all trees (None: one tree)
    restart_subgoals: int | None = None
    #: eqs. 4-5 tie-break: "keep" the velocity finger, "search" (either finger, drawn at random), or another of
    #: the mechanics module's strategies
    tie_break: str = "keep"
    #: a new contact is an overlap deeper than this (m); the motion stops just before it
    penetration_tol_m: float = 1e-5
    #: a configuration within this (max-norm of q) of a subgoal with the same contact state is a duplicate
    duplicate_tol: float = ranged(1e-4, ge=0)
    #: attempts to find a startable motion from one drawn subgoal
    tries_per_expansion: int = 8
    #: also draw 3-contact torque-held motions (the torque finger's exact equilibrium torque selects the
    #: configuration; stable ones only). Off by default: their range is a single torque, so open loop they
    #: rarely reproduce (the object stays where a 4-contact state holds it), though learning could fix that
    torque_held_motions: bool = False
    #: probability that an expansion is a simulated dynamic push / caging release instead of a quasi-static
    #: motion
    sim_probability: float = 0.25
    #: ... raised to this where caging is possible (one environment vertex, gravity turning the object)
    caging_probability: float = 0.6
    #: a push goes beyond the torque range by U[min, max] (N m); a release falls short of it by U[min,
    #: release_max]
    push_min_Nm: float = 0.05
    push_max_Nm: float = 1.0
    release_max_Nm: float = 0.3
    #: the velocity finger's move during a simulated transition: |dtheta| <= this, over U[0.3, 1.0] s
    sim_move_max_deg: float = 10.0
    #: simulated transitions: settle within this after the move, else rejected
    sim_max_settle_s: float = 1.5
    #: the settings of a task asking for several control-mode swaps
    multi_swap: MultiSwapConfig = field(default_factory=MultiSwapConfig)

    def for_task(self, min_swaps: int) -> SearchConfig:
        """These settings for a task asking for ``min_swaps`` control-mode swaps (``multi_swap`` applied if it
        asks for at least ``multi_swap.min_swaps``)."""
        m = self.multi_swap
        if min_swaps < m.min_swaps:
            return self
        return dataclasses.replace(self, tie_break=m.ties, restart_subgoals=m.restart_every)

    def __post_init__(self) -> None:
        check(self.max_subgoals >= 2, "max_subgoals", "must be >= 2")
        check(
            self.restart_subgoals is None or self.restart_subgoals >= 2,
            "restart_subgoals",
            f"must be null or >= 2, got {self.restart_subgoals}",
        )
        check(self.max_expansions >= 1, "max_expansions", "must be >= 1")
        check(self.max_time_s > 0, "max_time_s", "must be > 0")
        check(self.step_deg > 0, "step_deg", "must be > 0")
        check(0 < self.event_tol_deg < self.step_deg, "event_tol_deg", "must be in (0, step_deg)")
        check(
            0 < self.travel_min_deg <= self.travel_max_deg,
            "travel_min_deg",
            "needs 0 < min <= travel_max_deg",
        )
        check(0 <= self.goal_bias < 1, "goal_bias", "must be in [0, 1)")
        check(self.swap_weight >= 0, "swap_weight", f"must be >= 0, got {self.swap_weight}")
        check(self.selection in SELECTIONS, "selection", repr(self.selection), ", ".join(SELECTIONS))
        check(self.cell_mm > 0 and self.cell_deg > 0, "cell_mm", "cell_mm and cell_deg must be > 0")
        check(
            self.tie_break in PLANNER_TIE_BREAKS,
            "tie_break",
            repr(self.tie_break),
            ", ".join(PLANNER_TIE_BREAKS),
        )
        check(self.penetration_tol_m > 0, "penetration_tol_m", "must be > 0")
        check(self.tries_per_expansion >= 1, "tries_per_expansion", "must be >= 1")
        check(0 <= self.sim_probability <= 1, "sim_probability", "must be in [0, 1]")
        check(0 <= self.caging_probability <= 1, "caging_probability", "must be in [0, 1]")
        check(0 < self.push_min_Nm <= self.push_max_Nm, "push_min_Nm", "needs 0 < push_min_Nm <= push_max_Nm")
        check(self.release_max_Nm >= self.push_min_Nm, "release_max_Nm", "must be >= push_min_Nm")
        check(self.sim_move_max_deg >= 0, "sim_move_max_deg", "must be >= 0")
        check(self.sim_max_settle_s > 0, "sim_max_settle_s", "must be > 0")


@dataclass(frozen=True)
class ReferenceConfig:
    """Phase 2: timing of the velocity finger's quintics, torque references, manipulation modes."""

    #: the new velocity finger stays still this long after each control-mode swap (and at the start)
    hold_after_switch_s: float = 0.25
    #: the plan ends with the object at rest this long
    final_hold_s: float = 0.2
    #: no quintic is shorter than this
    min_segment_s: float = 0.3
    #: the time of a quintic is proportional to |d theta_V| + weight * |d phi_object| (rad) of its motion
    object_rotation_weight: float = 1.0
    #: trial 1's torque: tau_min + fraction * min(width, width_cap) of the torque range; trial 2's fraction
    #: differs
    trial1_fraction: float = 0.5
    trial2_fraction: float = 0.3
    width_cap_Nm: float = 0.6
    #: trial 2 differs from trial 1 by this (N m) where the range is degenerate (the two fractions coincide),
    #: and by this beyond trial 1's constant in dynamic / caging parts
    trial2_offset_Nm: float = 0.05
    #: caging: the torque finger applies this much less than its range's releasing end (N m)
    caging_margin_Nm: float = 0.02
    #: before a dynamic transition the torque is held at the push's constant for up to this long (the paper:
    #: 0.88 s)
    dynamic_lead_s: float = 0.5
    #: let the lead go on where the push's constant lies beyond the range's pushing end (labelled dynamic there):
    #: the object is then not held where the plan has it wait, and pushes off before the plan's push does
    lead_beyond_range: bool = True
    #: label quasi-static samples caging where gravity turns the object about its single environment vertex in
    #: the planned direction and the environment and the velocity finger hold it without the torque finger
    prefer_caging: bool = True
    #: a rotation slower than this (rad/s) does not count as gravity-driven turning
    caging_min_rate_radps: float = ranged(0.05, ge=0)
    #: shorter caging stretches (s) stay quasi-static
    caging_min_s: float = 0.1

    def __post_init__(self) -> None:
        check(self.hold_after_switch_s > 0, "hold_after_switch_s", "must be > 0")
        check(self.final_hold_s >= 0, "final_hold_s", "must be >= 0")
        check(self.min_segment_s > 0, "min_segment_s", "must be > 0")
        check(0 < self.trial1_fraction < 1, "trial1_fraction", "must be in (0, 1)")
        check(0 < self.trial2_fraction < 1, "trial2_fraction", "must be in (0, 1)")
        check(
            self.trial1_fraction != self.trial2_fraction,
            "trial2_fraction",
            "must differ from trial1_fraction",
        )
        check(self.width_cap_Nm > 0, "width_cap_Nm", "must be > 0")
        check(self.trial2_offset_Nm > 0, "trial2_offset_Nm", "must be > 0")
        check(self.caging_margin_Nm > 0, "caging_margin_Nm", "must be > 0")
        check(self.caging_min_s >= 0, "caging_min_s", "must be >= 0")
        check(self.dynamic_lead_s >= 0, "dynamic_lead_s", "must be >= 0")


@dataclass(frozen=True)
class PlannerConfig:
    """The whole planner: phase 1 search and phase 2 references."""

    name: str = "default"
    search: SearchConfig = field(default_factory=SearchConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
