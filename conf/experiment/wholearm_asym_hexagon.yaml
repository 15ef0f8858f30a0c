# @package _global_
# Whole-arm manipulation of the asymmetric hexagon learned over trials (SPEC §1, seed 001 Section V): PD feedback +
# PD-type ILC on the velocity-controlled finger (eqs. 6-7), optimisation-based ILC on the torque-controlled finger
# (eqs. 8-9), the roles swapping at the plan's control-mode swaps, the object measured by the camera only.
# Trial 1 (the plan with feedback only) misses the goal: the planned push is too weak for the heavier object and the
# weaker motors, which fall back onto the resting edge instead of tilting; the compliant velocity finger lags.
# Keys: ilcframe/wholearm/campaign/config.py (learner, controller, mismatch, trial, faults), wholearm.py
# (reference); docs/wholearm_ilc.md.
defaults:
  - /rig: two_finger
  - /object: asym_hexagon
  - /camera: default
  - /markers: default
  - /task: asym_hexagon          # the planner's task (conf/task) and settings (conf/planner)
  - /planner: uniform           # the search these results were measured with (conf/planner/uniform.yaml)
  - /schema/wholearm@learner: learner
  - /schema/wholearm@controller: controller
  - /schema/wholearm@mismatch: mismatch
  - /schema/wholearm@trial: trial
  - /schema/wholearm@faults: faults
  - /schema/wholearm@reference: reference
  - override /hydra/launcher: local_parallel   # `-m` sweeps run their jobs in parallel
  - _self_

experiment_name: wholearm_asym_hexagon
run_folder: wholearm_${task.name}   # trials/wholearm_<task>/: a campaign on a lab's own task is filed by it

campaign:
  n_trials: 17                  # paper: 17 trials

planner:                        # conf/planner/uniform.yaml, with this campaign's trial torques:
  reference:                    # tau_j = releasing end + fraction_j * min(width, width_cap) into the range
    trial1_fraction: 0.25       # trial 1: a quarter into the range (on the real, heavier object: too weak)
    trial2_fraction: 0.5        # trial 2: half way (eq. 9 needs two different torques)

learner:
  max_step_Nm: 0.01             # a trust region on the torque step per trial (null: none, as in the paper)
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
