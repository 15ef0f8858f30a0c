"""The rolled regular hexagon (docs/wholearm_ilc.md "Rolled regular hexagon"; docs/planner_roll.md) on its seed-4
plan with the campaign's own config: trial 1 does not roll the mismatched object, the learned trials do, and the
errors fall. Reduced: 12 of 17 trials, the plan made into a temporary cache (~20 s of planning).

Reference values measured when the config was made (campaign seed 0): position 8.48, 1.13, ..., 0.68 mm at trial
12; orientation 43.0 deg -> 3.06 -> 2.69 deg; every trial from 2 on ends at the goal (5 mm, 2 deg).
"""

from __future__ import annotations

import numpy as np
import pytest
from _support import run_trials

N_TRIALS = 12


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    cache = tmp_path_factory.mktemp("plans")
    overrides = [
        "experiment=wholearm_regular_hexagon_roll",
        "campaign.progress=false",
        f"reference.plan.cache_dir={cache}",
    ]
    return run_trials(overrides, N_TRIALS)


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
