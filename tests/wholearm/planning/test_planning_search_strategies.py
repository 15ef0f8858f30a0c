"""Phase 1's search strategies (docs/planner.md "Search strategies"): the eager caging release where gravity
turns the object toward the goal, the selection of a uniform expansion by cells of the object pose, and the
re-use of a motion followed before (which must leave the network exactly as without it)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ilcframe.errors import ConfigError, InfeasiblePlanError
from ilcframe.wholearm.planning.config import GoalConfig, MultiSwapConfig, SearchConfig
from ilcframe.wholearm.planning.features import Feature
from ilcframe.wholearm.planning.goal import GoalTest
from ilcframe.wholearm.planning.network import Subgoal
from ilcframe.wholearm.planning.planner import mechanics_for, search
from ilcframe.wholearm.planning.subgoals import SubgoalSearch
from ilcframe.wholearm.planning.task import goal_pose, setup_task

pytestmark = pytest.mark.slow  # end-to-end: the fast tier (-m 'not slow') skips it


def _with_search(cfg, **changes):
    return dataclasses.replace(cfg, search=dataclasses.replace(cfg.search, **changes))


def _signature(net):
    return [(s.parent, s.event, np.round(s.q, 12).tolist()) for s in net.subgoals]


def test_config_refuses_bad_strategy_settings():
    with pytest.raises(ConfigError, match="selection"):
        SearchConfig(selection="voronoi")
    with pytest.raises(ConfigError, match="cell_mm"):
        SearchConfig(cell_deg=0.0)


def _roll_search(make_task, make_planner) -> tuple[SubgoalSearch, object]:
    setup = setup_task(make_task("regular_hexagon_roll"))
    cfg = make_planner(0)
    g = setup.task.goal
    goal = GoalTest(setup.goal_pose, g.tol_position_m, np.deg2rad(g.tol_orientation_deg))
    return SubgoalSearch(mechanics_for(setup, cfg), cfg.search, goal), setup


@pytest.mark.parametrize("tilt_deg, toward", [(20.0, False), (29.0, False), (31.0, True), (45.0, True)])
def test_eager_caging_only_where_gravity_turns_the_object_toward_the_goal(make_task, make_planner, tilt_deg, toward):
    """The regular hexagon tilted CCW about its floor vertex v4: its centre of mass (the centre, side 50 mm)
    passes over v4 at 30 deg (the interior angle is 120 deg), so gravity turns it on toward the roll's goal
    (60 deg CCW) past 30 deg and back onto its edge below."""
    s, setup = _roll_search(make_task, make_planner)
    pose = goal_pose(setup.obj, GoalConfig(rest_edge=4, x_m=setup.task.initial.x_m, tilt_deg=tilt_deg))
    q = np.r_[setup.q_init[:2], pose]
    node = Subgoal(0, q, None, "test", 0, (Feature("floor", None, "object", 4, 2),), (), None, s.goal(q))
    # gravity's moment about v4, by hand: M = m (r_x g_y - r_y g_x), r from v4 to the centre of mass
    c, si = np.cos(pose[2]), np.sin(pose[2])
    R = np.array([[c, -si], [si, c]])
    r = R @ (setup.obj.com - setup.obj.vertices[4])
    g = setup.rig.gravity
    assert s.gravity_turn(node) == pytest.approx(setup.obj.mass * (r[0] * g[1] - r[1] * g[0]), rel=1e-9)
    assert g[0] == 0 and g[1] < 0  # so the moment turns the object CCW exactly when the centre is left of v4
    assert bool(s.gravity_turn(node) > 0) == bool(r[0] < 0)
    assert s.caging_toward_goal(node) is toward
    # touching the environment at two vertices the object cannot fall: no caging
    two = dataclasses.replace(node, touching=(*node.touching, Feature("floor", None, "object", 5, 2)))
    assert s.gravity_turn(two) == 0.0 and not s.caging_toward_goal(two)


def test_cell_selection_files_subgoals_by_object_pose_and_plans_reproducibly(setups, make_planner):
    setup = setups["asym_hexagon"]
    cfg = _with_search(make_planner(3), selection="cell", cell_mm=5.0, cell_deg=5.0)
    a, b = search(setup, cfg), search(setup, cfg)
    assert _signature(a) == _signature(b) and a.goal_index is not None
    search_ = SubgoalSearch(mechanics_for(setup, cfg), cfg.search, GoalTest(setup.goal_pose, 0.005, 0.03))
    cells, keys = {}, []
    q = np.r_[setup.q_init[:2], 0.0124, 0.0301, np.deg2rad(-7.0)]
    for i, dq in enumerate(([0, 0, 0, 0, 0], [0, 0, 0.002, 0.001, np.deg2rad(1.0)], [0, 0, 0.004, 0, 0])):
        search_._file(Subgoal(i, q + np.asarray(dq), None, "test", 0, (), (), None, 1.0), cells, keys)
    # x 12.4 / 14.4 mm -> cell 2, 16.4 mm -> cell 3; y 30.1 / 31.1 mm -> cell 6; -7 / -6 deg -> cell -2
    assert keys == [(2, 6, -2), (3, 6, -2)]
    assert [n.index for n in cells[(2, 6, -2)]] == [0, 1] and [n.index for n in cells[(3, 6, -2)]] == [2]


def test_a_motion_followed_before_is_reused_and_the_network_is_unchanged(setups, make_planner, monkeypatch):
    """The re-use of ``SubgoalSearch._follow`` against following every motion afresh: the same network to the
    last bit (seed 0 of the asymmetric tilt re-draws 24 of its 77 motions, the fast planner)."""
    setup = setups["asym_hexagon"]
    cfg = make_planner(0)
    reused = []
    original = SubgoalSearch._follow

    def counting(self, node, kept, sign, travel):
        before = self._followed.get((node.index, kept, sign))
        motion = original(self, node, kept, sign, travel)
        reused.append(before is not None and self._followed[(node.index, kept, sign)] is before)
        return motion

    monkeypatch.setattr(SubgoalSearch, "_follow", counting)
    a = search(setup, cfg)
    monkeypatch.setattr(
        SubgoalSearch,
        "_follow",
        lambda self, node, kept, sign, travel: self.follower.follow(kept, node.q, sign, travel, self.goal),
    )
    b = search(setup, cfg)
    assert sum(reused) >= 1, "the seed no longer re-draws a motion: pick another"
    assert [(s.parent, s.event, s.q.tobytes()) for s in a.subgoals] == [
        (s.parent, s.event, s.q.tobytes()) for s in b.subgoals
    ]


def test_the_goal_pool_counts_missing_swaps_only_with_a_swap_weight(make_task, make_planner):
    s, _ = _roll_search(make_task, make_planner)
    s.min_swaps = 3
    one_swap = Subgoal(1, np.zeros(5), None, "test", 0, (), (), None, 0.5, swaps=1)
    assert s.pool_rank(one_swap) == 0.5  # the default weight 0: the goal distance alone
    s.cfg = dataclasses.replace(s.cfg, swap_weight=2.0)
    assert s.pool_rank(one_swap) == pytest.approx(0.5 + 2.0 * 2)
    assert s.pool_rank(dataclasses.replace(one_swap, swaps=4)) == 0.5  # no more than required is rewarded


def test_multi_swap_settings_apply_only_to_tasks_asking_for_several_swaps():
    cfg = SearchConfig()
    assert cfg.tie_break == "keep" and cfg.restart_subgoals is None
    assert cfg.for_task(1) is cfg  # the one-swap tasks keep the search they were measured with
    three = cfg.for_task(3)
    assert (three.tie_break, three.restart_subgoals) == ("search", 100)
    assert dataclasses.replace(three, tie_break="keep", restart_subgoals=None) == cfg  # nothing else changes
    with pytest.raises(ConfigError, match="restart_subgoals"):
        SearchConfig(restart_subgoals=1)
    with pytest.raises(ConfigError, match="ties"):
        MultiSwapConfig(ties="sometimes")


def test_restarts_leave_a_search_that_succeeds_before_them_unchanged_and_are_reproducible(setups, make_planner):
    setup = setups["asym_hexagon"]
    cfg = make_planner(0)
    plain = search(setup, cfg)
    late = search(setup, _with_search(cfg, restart_subgoals=len(plain.subgoals) + 1))
    assert late.trees == 1 and _signature(late) == _signature(plain)
    # restarting before that goal: later trees draw from their own streams, the same for the same seed
    a = search(setup, _with_search(cfg, restart_subgoals=4, max_time_s=600.0))
    b = search(setup, _with_search(cfg, restart_subgoals=4, max_time_s=600.0))
    assert a.trees > 1 and a.trees == b.trees and _signature(a) == _signature(b)
    assert len(a.subgoals) <= 4 and a.path()[0].index == 0


def test_a_goal_subgoal_whose_plan_is_refused_is_no_goal(setups, make_planner):
    """``accept`` (the planner passes the schedule's own check, references.schedule_problem) refusing the first
    goal subgoal: the search goes on to another one; refusing all of them: the failure says why."""
    setup = setups["asym_hexagon"]
    cfg = make_planner(0)
    mech = mechanics_for(setup, cfg)
    g = setup.task.goal
    goal = GoalTest(setup.goal_pose, g.tol_position_m, np.deg2rad(g.tol_orientation_deg))
    first = SubgoalSearch(mech, cfg.search, goal, g.min_swaps).run(setup.q_init, setup.V0)
    refused = []

    def once(path):
        if refused:
            return None
        refused.append(path[-1].index)
        return "too long for the test"

    second = SubgoalSearch(mech, cfg.search, goal, g.min_swaps, accept=once).run(setup.q_init, setup.V0)
    assert refused == [first.goal_index] and second.goal_index > first.goal_index
    path = second.path()
    assert path[0].index == 0 and path[-1].goal_distance <= 1.0 + 1e-9
    never = SubgoalSearch(
        mech, dataclasses.replace(cfg.search, max_subgoals=first.goal_index + 30), goal, g.min_swaps,
        accept=lambda path: "too long for the test",
    )
    with pytest.raises(InfeasiblePlanError, match="plan was refused; the first: too long for the test"):
        never.run(setup.q_init, setup.V0)
