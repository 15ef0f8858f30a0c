# @package _global_
# Whole-arm ILC on the 60 deg roll of the regular hexagon onto its next edge (docs/planner_roll.md; SPEC §1, seed 001
# Section V.B): the rig with the 10 mm stop, the planner's seed-4 plan (quasi-static 0-1.66 s, a dynamic push with
# its constant torque 1.44-3.05 s, quasi-static, the swap at 3.50 s, caging 4.28-5.07 s, quasi-static slide to the
# goal). Same mismatch and servo as wholearm_regular_hexagon. Measured (campaign seed 0): trial 1 (a quarter into
# the range, push constant 0.175 N m) does not roll the heavier object (it stays on edge 4, 60 deg from the goal);
# trial 2 (0.15 N m harder, push constant 0.225 N m) rolls it onto edge 3 at the goal; from there the velocity
# finger's ILC, the quasi-static segments and (learn_caging) the caging torque lower both errors, to a plateau set
# by the push window, which the range rules freeze for this plan (no constant passes them: docs/wholearm_ilc.md,
# "Rolled regular hexagon").
defaults:
  - /rig: two_finger_stop
  - /object: regular_hexagon
  - /camera: default
  - /markers: default
  - /task: regular_hexagon_roll  # the planner's task (conf/task) and settings (conf/planner)
  - /planner: uniform           # the search these results were measured with (conf/planner/uniform.yaml)
  - /schema/wholearm@learner: learner
  - /schema/wholearm@controller: controller
  - /schema/wholearm@mismatch: mismatch
  - /schema/wholearm@trial: trial
  - /schema/wholearm@faults: faults
  - /schema/wholearm@reference: reference
  - override /hydra/launcher: local_parallel   # `-m` sweeps run their jobs in parallel
  - _self_

experiment_name: wholearm_regular_hexagon_roll
run_folder: wholearm_${task.name}   # trials/wholearm_<task>/: a campaign on a lab's own task is filed by it

campaign:
  n_trials: 17                  # both errors level off by trial ~16 (25 trials: no further gain, measured)

planner:                        # conf/planner/uniform.yaml, with this campaign's seed and trial torques:
  search:
    seed: 4                     # the default seed 0 finds no roll plan (docs/planner_roll.md)
    max_time_s: 120.0           # the subgoal count, not the clock, ends the search (as test_planning_roll.py)
  reference:                    # tau_j = releasing end + fraction_j * min(width, width_cap) into the range
    trial1_fraction: 0.25       # trial 1: a quarter into the range: the real, heavier object does not roll
    trial2_fraction: 0.5        # trial 2: 0.15 N m harder before the push: rolls (measured; 0.75 rolls too but
                                # starts 23 % worse, 1.39 vs 1.13 mm; the planner's 0.5 / 0.3 rolls only from
                                # trial 4 and drifts back up to 1.1 mm by trial 20)

controller:                     # eq. 6 feedback of the velocity-controlled finger on the trial rig
  kP_Nm_per_rad: 50.0           # as wholearm_regular_hexagon (not retuned): RMS joint error 0.43 deg in trial 1,
  kD_Nms_per_rad: 2.0           # 0.065 deg at trial 17 (measured)

learner:
  kLP: 8.0                      # N m/rad: kLP/kP = 0.16 and kLD/kLP = 2 as the paper's asymmetric gains on the
  kLD: 16.0                     # asymmetric campaign's servo (0.5, 1.0 on kP = 3): the same ~16 % per trial
  cost_horizon_s: 0.3           # J(t) averaged over [t, t + 0.3 s): within the 0.79 s caging stretch (1 s, as the
                                # regular campaign, reaches past it: caging error 1.3 deg vs 0.8 at trial 25; 0:
                                # 1.6 deg); the totals are the same within 2 % (measured)
  max_step_Nm: 0.03             # a trust region on the torque step per trial (null: none, as in the paper)
  learn_caging: true            # the caging release's torque is learned too (caging-stretch orientation error
                                # 3.0 -> 0.8 deg; false: it stays at 3.0 deg); the push window cannot learn here
mismatch:                       # the real rig against the planner's model
  object_mass_scale: 1.25       # 441 g instead of 353 g
  object_com_offset_m: [0.004, -0.003]
  tilt_offset_deg: 3.0          # 18 deg instead of 15 deg
  joint_viscous_Nms: [0.08, 0.08]
  joint_coulomb_Nm: [0.02, 0.02]
  torque_constant_scale: [0.85, 0.85]   # the motors deliver 15 % less than commanded
  marker_offset_m: [[0.0006, -0.0004], [-0.0005, 0.0003], [0.0003, 0.0005]]

trial:
  goal_tol_orientation_deg: 2.0     # the task's goal tolerance (conf/task)

faults:
  max_deviation_m: 0.08          # the object is off the palm: dropped
