# @package _global_
# Whole-arm ILC on the paper's whole manipulation (docs/wholearm_roll.md): the asymmetric hexagon (SPEC §1,
# 353 g) rolled 63.8 deg about vertex 4 from edge 4 onto edge 3, on the rig with the stop 20 mm left
# (conf/rig/two_finger_stop_left.yaml, conf/task/asym_hexagon_roll.yaml), with three control-mode swaps and
# quasi-static, dynamic and caging stretches like the paper's seed-001 plan. The default planner (seed 0; for a
# three-swap task ties of the rank rule drawn by the search, planner.search.multi_swap) plans it in 34 subgoals. The push's constant is learned apart from
# any lead (learner.push_constant: split). Mismatch, servo and learner as wholearm_regular_hexagon_roll.
# Measured (campaign seed 0, 17 trials): RMS object position 1.92 mm at trial 1, 0.46 mm at trial 17 (24 %); every
# trial ends at the goal; the push constant rises from the plan's 0.95 to 1.43 N m (docs/wholearm_roll.md "The asymmetric hexagon's campaign").
defaults:
  - /rig: two_finger_stop_left
  - /object: asym_hexagon
  - /camera: default
  - /markers: default
  - /task: asym_hexagon_roll     # the planner's task (conf/task) and settings (conf/planner)
  - /planner: default
  - /schema/wholearm@learner: learner
  - /schema/wholearm@controller: controller
  - /schema/wholearm@mismatch: mismatch
  - /schema/wholearm@trial: trial
  - /schema/wholearm@faults: faults
  - /schema/wholearm@reference: reference
  - override /hydra/launcher: local_parallel   # `-m` sweeps run their jobs in parallel
  - _self_

experiment_name: wholearm_asym_hexagon_roll
run_folder: wholearm_${task.name}   # trials/wholearm_<task>/: a campaign on a lab's own task is filed by it

campaign:
  n_trials: 17                  # both errors level off by trial ~16 (25 trials: no further gain, measured)

planner:                        # conf/planner/default.yaml, with this campaign's clock, trial torques and lead:
  search:
    max_time_s: 120.0           # the subgoal count, not the clock, ends the search (34 subgoals, 6 s, measured)
  reference:                    # tau_j = releasing end + fraction_j * min(width, width_cap) into the range
    trial1_fraction: 0.25       # measured, trial 17 / trial 1: 0.46 / 1.92 mm (24 %); the planner's 0.5 / 0.3:
    trial2_fraction: 0.5        # 0.49 / 2.06 mm (24 %) but 0.57 mm (28 %) at trial 15
    lead_beyond_range: false    # no push constant held where it would push the object off early: with the default
                                # lead (0.5 s beyond the range) the heavier object rolls 0.5 s before the plan and
                                # the RMS error stays at 9-7 mm over 17 trials (measured)

controller:                     # eq. 6 feedback of the velocity-controlled finger on the trial rig
  kP_Nm_per_rad: 50.0           # as wholearm_regular_hexagon (not retuned): RMS joint error 0.43 deg in trial 1,
  kD_Nms_per_rad: 2.0           # 0.065 deg at trial 17 (measured)

learner:
  kLP: 8.0                      # N m/rad: kLP/kP = 0.16 and kLD/kLP = 2 as the paper's asymmetric gains on the
  kLD: 16.0                     # asymmetric campaign's servo (0.5, 1.0 on kP = 3): the same ~16 % per trial
  cost_horizon_s: 0.3           # J(t) averaged over [t, t + 0.3 s): within the 0.79 s caging stretch (1 s, as the
                                # regular campaign, reaches past it: caging error 1.3 deg vs 0.8 at trial 25; 0:
                                # 1.6 deg); the totals are the same within 2 % (measured)
  max_step_Nm: 0.03             # a trust region on the torque step per trial (null: none, as in the paper), measured:
                                # 0.05 reaches 0.34 mm at trial 17 but swings (0.47-0.79 mm over trials 11-16);
                                # null overshoots into pushes too weak to roll (6.5 mm, goal missed from trial 9)
  learn_caging: true            # the caging release's torque is learned too
  push_constant: split          # the push's constant learned apart from its quasi-static lead (docs/wholearm_roll.md)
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
