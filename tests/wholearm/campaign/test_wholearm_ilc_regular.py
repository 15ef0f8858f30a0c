"""The regular-hexagon campaign (seed 001 Section V, Figs. 13-14) on its seed-0 plan with the campaign's own config:
trial 1 misses the goal, the combined ILC tilts the hexagon and both errors fall until it ends at the goal.

Reduced settings: 12 of the campaign's 17 trials (the goal is first reached at trial 10), the plan made into a
temporary cache. Reference values: the task's goal tolerance (5 mm, 2 deg) and the campaign measured when the config
was tuned (docs/wholearm_ilc.md, "Measured"); each tolerance says how far the measurement is from it.
"""

from __future__ import annotations

import numpy as np
import pytest
from _support import run_trials

pytestmark = pytest.mark.slow  # end-to-end: the fast tier (-m 'not slow') skips it

N_TRIALS = 12


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    cache = tmp_path_factory.mktemp("plans")
    overrides = ["experiment=wholearm_regular_hexagon", "campaign.progress=false", f"reference.plan.cache_dir={cache}"]
    return run_trials(overrides, N_TRIALS)


def test_open_loop_slides_instead_of_tilting(campaign):
    # trial 1 (planned torque, feedback only) on the mismatched rig: the hexagon never tilts and ends 13.4 deg from
    # the goal orientation (measured); > 10 deg says the tilt did not happen at all
    assert campaign["reached_goal"][0] == 0.0
    assert campaign["final_orientation_error_rad"][0] > np.deg2rad(10.0)


def test_trial_two_crosses_the_tilt_threshold(campaign):
    # trial 2's torque is 0.3 N m harder than trial 1's, past the threshold between sliding and tilting (measured on
    # the rig: 0.17-0.20 N m with a stiff servo): the hexagon tilts (final error measured 4.3 deg; < 8 deg)
    assert campaign["final_orientation_error_rad"][1] < np.deg2rad(8.0)


def test_both_errors_fall_and_the_goal_is_reached(campaign):
    pos, ori = campaign["rms_object_position_error_m"], campaign["rms_object_orientation_error_rad"]
    vel = campaign["rms_velocity_finger_error_rad"]
    # from trial 2 on every trial is better than the last (measured: by 7-11 % per trial); a fall back onto the
    # sliding branch (no tilt) raises both by ~2x
    assert np.all(np.diff(pos[1:]) < 0) and np.all(np.diff(ori[1:]) < 0)
    # last / first: position 0.44, orientation 0.17, velocity finger 0.57 at trial 12 (measured)
    assert pos[-1] < 0.6 * pos[0]
    assert ori[-1] < 0.3 * ori[0]
    assert vel[-1] < 0.8 * vel[0]
    # the goal (5 mm, 2 deg): reached from trial 10 on (measured final errors at trial 12: 1.9 mm / 1.57 deg)
    assert campaign["reached_goal"][-1] == 1.0
