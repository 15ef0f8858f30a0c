"""The rolled regular hexagon (docs/wholearm_ilc.md "Rolled regular hexagon"; docs/planner_roll.md) on its seed-4
plan with the campaign's own config: trial 1 does not roll the mismatched object, the learned trials do, and the
errors fall. Reduced: 12 of 17 trials, the plan made into a temporary cache (~20 s of planning).

With `learner.push_constant: split` (8 trials) the push constant learns (docs/wholearm_roll.md).

Reference values measured when the config was made (campaign seed 0): position 8.48, 1.13, ..., 0.68 mm at trial
12; orientation 43.0 deg -> 3.06 -> 2.69 deg; every trial from 2 on ends at the goal (5 mm, 2 deg).
"""

from __future__ import annotations

import numpy as np
import pytest
from _support import campaign_overrides, run_trials

pytestmark = pytest.mark.slow  # end-to-end: the fast tier (-m 'not slow') skips it

N_TRIALS = 12
N_SPLIT_TRIALS = 8


def _overrides(cache) -> list[str]:
    return campaign_overrides("wholearm_regular_hexagon_roll", cache)


@pytest.fixture(scope="module")
def campaign(plan_cache):
    return run_trials(_overrides(plan_cache), N_TRIALS)


@pytest.fixture(scope="module")
def split_campaign(plan_cache):  # the same plan (cached by the fixture above), push and lead learned apart
    return run_trials([*_overrides(plan_cache), "++learner.push_constant=split"], N_SPLIT_TRIALS)


def test_trial_one_does_not_roll_the_heavier_object(campaign):
    # the planned trial-1 torque on the 25 % heavier object: it stays on its start edge, 60 deg from the goal
    assert campaign["reached_goal"][0] == 0.0
    assert campaign["final_orientation_error_rad"][0] > np.deg2rad(50.0)


def test_the_learned_trials_roll_it_onto_the_next_edge_and_the_errors_fall(campaign):
    assert np.all(campaign["reached_goal"][1:] == 1.0)  # trials 2-12 end at the goal (measured: <= 0.11 deg)
    pos, ori = campaign["rms_object_position_error_m"], campaign["rms_object_orientation_error_rad"]
    vel = campaign["rms_velocity_finger_error_rad"]
    # measured from trial 2 to 12: position 1.13 -> 0.68 mm (0.60), orientation 3.06 -> 2.69 deg (0.88), velocity
    # finger 0.37 -> 0.11 deg (0.29); the push window cannot learn on this plan, which bounds the orientation
    assert pos[-1] < 0.7 * pos[1] and ori[-1] < 0.95 * ori[1] and vel[-1] < 0.4 * vel[1]
    assert np.all(np.diff(pos[1:]) < 1e-5)  # no trial worse than the last by more than 0.01 mm


def test_the_merged_window_never_learns_the_push(campaign):
    push, lead = campaign["push_torque_Nm"], campaign["push_lead_torque_Nm"]
    np.testing.assert_allclose(push, lead)  # one constant
    assert np.all(push[2:] == push[1])  # frozen at trial 2's (docs/wholearm_ilc.md "Rolled regular hexagon")


def test_split_push_constant_learns_the_push_and_keeps_the_goal(split_campaign):
    # measured (seed 0): push 0.175, 0.225, 0.255 (the 0.03 N m trust region), 0.250, 0.240, 0.232, 0.227, 0.227;
    # the lead stays at trial 2's 0.225 (its quasi-static range refuses the secant's steps)
    push, lead = split_campaign["push_torque_Nm"], split_campaign["push_lead_torque_Nm"]
    assert push[2] > push[1] + 0.01 and np.ptp(push[2:]) > 0.01  # the push moves after trial 2
    assert np.all(lead[2:] == lead[1])
    assert np.all(split_campaign["reached_goal"][1:] == 1.0)
    pos = split_campaign["rms_object_position_error_m"]
    # measured: 1.126 mm (trial 2), 1.417 (3: the harder push), then down to 0.746 mm at trial 8
    assert pos[-1] < 0.75 * pos[1]
