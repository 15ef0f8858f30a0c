"""The paper's whole manipulation learned (docs/wholearm_roll.md "The asymmetric hexagon's campaign"): the
asymmetric hexagon rolled onto its next edge with three control-mode swaps, ``experiment=wholearm_asym_hexagon_roll``
with its own config (seed-0 plan, the mismatched rig with the camera in the loop). Reduced: 10 of 17 trials, the
plan made into a temporary cache (~6 s of planning).

Reference values measured when the config was made (campaign seed 0): RMS object position 1.92, 1.78, 1.57, ...,
0.81 mm at trial 10 (0.46 mm at trial 17); the push constant 0.949 (the plan's), 0.999 (trial 2's offset), then
+0.03 N m per trial (the trust region ``max_step_Nm``) to 1.239 N m at trial 10: the heavier object (x 1.25) on the
weaker motors (x 0.85) needs about 1.25 / 0.85 = 1.47 times the model's push. Every trial ends at the goal.
"""

from __future__ import annotations

import numpy as np
import pytest
from _support import campaign_overrides, run_trials

pytestmark = pytest.mark.slow  # end-to-end: the fast tier (-m 'not slow') skips it

N_TRIALS = 10


def _overrides(cache) -> list[str]:
    return campaign_overrides("wholearm_asym_hexagon_roll", cache)


@pytest.fixture(scope="module")
def campaign(plan_cache):
    return run_trials(_overrides(plan_cache), N_TRIALS)


def test_every_trial_rolls_the_heavier_object_onto_edge_three(campaign):
    assert np.all(campaign["reached_goal"] == 1.0)  # measured: <= 0.49 mm and 0.1 deg from the goal at the end


def test_the_errors_fall(campaign):
    pos, vel = campaign["rms_object_position_error_m"], campaign["rms_velocity_finger_error_rad"]
    # measured: position 1.92 -> 0.81 mm (0.42), velocity finger 0.35 -> 0.13 deg (0.37) over 10 trials
    assert pos[-1] < 0.5 * pos[0] and vel[-1] < 0.5 * vel[0]
    assert np.all(np.diff(pos[1:]) < 1e-5)  # from trial 2 on no trial worse than the last by more than 0.01 mm


def test_the_push_constant_is_learned_harder(campaign):
    push = campaign["push_torque_Nm"]
    assert push[1] == pytest.approx(push[0] + 0.05, abs=1e-6)  # trial 2: the plan's offset (trial2_offset_Nm)
    steps = np.diff(push[1:])
    assert np.all(steps > 0) and np.all(steps <= 0.03 + 1e-9)  # up, within the trust region
    assert push[-1] > push[0] + 0.2


def test_the_default_lead_pushes_the_object_off_early(plan_cache, campaign):
    """With the push constant held through the 0.5 s lead where it lies beyond the range (the planner's default),
    the heavier object rolls when the lead starts, 0.5 s before the plan (measured: 9.66 mm RMS in trial 1)."""
    early = run_trials([*_overrides(plan_cache), "planner.reference.lead_beyond_range=true"], 1)
    assert early["rms_object_position_error_m"][0] > 3 * campaign["rms_object_position_error_m"][0]
