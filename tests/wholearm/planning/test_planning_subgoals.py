"""Phase 1: the randomized subgoal network is reproducible, assigns control modes by the rank rule (eqs. 4-5),
swaps the fingers' roles where the contact state requires, and explains an infeasible task."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from ilcframe.errors import ConfigError, InfeasiblePlanError
from ilcframe.wholearm.planning.dynamic import SimMotion
from ilcframe.wholearm.planning.planner import mechanics_for, search
from ilcframe.wholearm.planning.task import setup_task


def _signature(net):
    return [(s.parent, s.event, s.velocity_finger, np.round(s.q, 12).tolist()) for s in net.subgoals]


def test_same_seed_same_network_other_seed_other_network(setups, make_planner):
    setup = setups["asym_hexagon"]
    a = search(setup, make_planner(9))
    b = search(setup, make_planner(9))
    c = search(setup, make_planner(0))
    assert _signature(a) == _signature(b)
    assert _signature(a) != _signature(c)
    assert a.goal_index is not None and a.path()[0].index == 0


@pytest.mark.parametrize("name", ["asym_hexagon", "regular_hexagon"])
def test_path_modes_follow_the_rank_rule_and_swap(setups, make_planner, name):
    setup = setups[name]
    cfg = make_planner(0)
    mech = mechanics_for(setup, cfg)
    net = search(setup, cfg, mech)
    path = net.path()
    swaps = 0
    for prev, sub in itertools.pairwise(path):
        m = sub.motion
        S = m.S if not isinstance(m, SimMotion) else prev.touching
        asg = mech.assignment(S, prev.q, prev.velocity_finger)
        # "keep" tie-break: a tie keeps the previous finger, otherwise the smaller rank(G_C) wins
        assert sub.velocity_finger == (prev.velocity_finger if asg.tie else asg.velocity_finger)
        if sub.velocity_finger != prev.velocity_finger:
            swaps += 1
            assert not asg.tie and asg.ranks[sub.velocity_finger] < asg.ranks[1 - sub.velocity_finger]
    assert swaps >= 1 == setup.task.goal.min_swaps
    end = path[-1].q
    assert net.subgoals[net.goal_index].goal_distance <= 1.0
    goal = setup.goal_pose
    assert np.hypot(*(end[2:4] - goal[:2])) <= setup.task.goal.tol_position_m
    # a rotation on the environment: the object turned while touching the floor at one vertex
    assert abs(end[4] - setup.q_init[4]) > np.deg2rad(10)
    assert len({f.vertex for f in path[-1].touching if f.finger is None}) == 1


def test_infeasible_task_explains_what_was_explored(make_task, make_planner):
    task = make_task("asym_hexagon")
    far = dataclasses.replace(task, goal=dataclasses.replace(task.goal, tilt_deg=-45.0))
    cfg = make_planner(0)
    cfg = dataclasses.replace(cfg, search=dataclasses.replace(cfg.search, max_expansions=40, max_time_s=300.0))
    with pytest.raises(InfeasiblePlanError) as e:
        search(setup_task(far), cfg)
    msg = str(e.value)
    for part in (
        "max_expansions=40",
        "subgoals in",
        "contact states",
        "motions ended by",
        "closest subgoal",
        "deg from the goal",
        "blocking constraints",
        "raise planner.search budgets",
    ):
        assert part in msg, part
    # the named reason: the turn still needed (clockwise, toward -45 deg) and what stopped or refused the motions
    why = next(line for line in msg.splitlines() if line.startswith("why:"))
    assert "clockwise" in why and ("deg still to turn" in why or "deg from the goal orientation" in why)
    assert "stopped by" in why or "could not start there" in why


def test_goal_at_the_start_is_a_config_error(make_task, make_planner):
    task = make_task("asym_hexagon")
    same = dataclasses.replace(
        task, goal=dataclasses.replace(task.goal, x_m=0.0, tilt_deg=0.0, min_swaps=0)
    )
    with pytest.raises(ConfigError, match=r"task\.goal"):
        search(setup_task(same), make_planner(0))


def test_shortcut_removes_detours_on_one_contact_family(setups, make_planner):
    from ilcframe.wholearm.planning.motion import Follower
    from ilcframe.wholearm.planning.shortcut import shortcut
    from ilcframe.wholearm.planning.subgoals import motion_settings

    setup = setups["asym_hexagon"]
    cfg = make_planner(0)
    mech = mechanics_for(setup, cfg)
    path = search(setup, cfg, mech).path()
    short = shortcut(path, Follower(mech, motion_settings(cfg.search)))
    # this seed's tree slides the object right and back left along the floor before the left edge contact
    assert len(short) < len(path)
    assert short[0] is path[0] and short[-1].index == path[-1].index
    np.testing.assert_array_equal(short[-1].q, path[-1].q)
    for a, b in itertools.pairwise(short):
        m = b.motion
        assert b.parent == a.index
        np.testing.assert_allclose(m.path_q[0], a.q, atol=1e-12)
        np.testing.assert_array_equal(m.path_q[-1], b.q)
        assert np.all(np.diff(m.path_theta) * np.sign(m.path_theta[-1] - m.path_theta[0]) > 0)  # monotone
        for q in m.path_q:
            assert np.max(np.abs(mech.geo.gaps(m.S, q))) <= 1e-9
