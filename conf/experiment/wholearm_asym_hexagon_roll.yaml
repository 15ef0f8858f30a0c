# @package _global_
# Whole-arm ILC on the paper's whole manipulation (issue 16; docs/wholearm_roll.md): the asymmetric hexagon (SPEC §1,
# 353 g) rolled 63.8 deg about vertex 4 from edge 4 onto edge 3, on the rig with the stop 20 mm left
# (conf/rig/two_finger_stop_left.yaml, conf/task/asym_hexagon_roll.yaml), with three control-mode swaps and
# quasi-static, dynamic and caging stretches like the paper's seed-001 plan. The default search (cells, eager
# caging) reaches this goal pose for most seeds but with fewer than three swaps; ranking the goal pool by the swaps
# still missing (swap_weight) gives a three-swap plan for seed 3 (docs/wholearm_roll.md "Item 1"). The push
# constant is learned apart from its lead (learner.push_constant: split). Mismatch, servo and learner as
# wholearm_regular_hexagon_roll. NOT YET LEARNED: measured (campaign seed 0) no trial reaches the goal (each ends
# 11-12 mm and 38-39 deg off; RMS position 8.43 mm at trial 1, 6.31 mm at trial 17, against the issue's 25 %); the
# cause is open (docs/wholearm_roll.md "Item 2").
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

campaign:
  n_trials: 17                  # both errors level off by trial ~16 (25 trials: no further gain, measured)

planner:                        # conf/planner/default.yaml, with this campaign's seed, goal pool and trial torques:
  search:
    seed: 3                     # the seed that plans the three swaps with swap_weight 5 (1 of 8 seeds: docs)
    swap_weight: 5.0            # the goal pool ranks a subgoal by its distance + 5 x the swaps it still lacks
    max_time_s: 120.0           # the subgoal count, not the clock, ends the search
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
