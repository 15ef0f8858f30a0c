# @package _global_
# Whole-arm manipulation of the regular hexagon learned over trials (SPEC §1, seed 001 Section V, Figs. 13-14): PD
# feedback + PD-type ILC on the velocity-controlled finger (eqs. 6-7), optimisation-based ILC on the torque-controlled
# finger (eqs. 8-9), the roles swapping at the plan's control-mode swap, the object measured by the camera only.
# Same rig and mismatch as wholearm_asym_hexagon. The tilt needs the guiding (right) finger to press ~1.2-1.4 N m and
# the left one to push ~0.2 N m harder than the plan's trial-1 torque; with less push the hexagon slides flat along
# the frictionless palm instead (a threshold: just below it the error is larger, so eq. 9's local secant walks away
# from it). Hence, unlike the asymmetric campaign: a stiffer servo with ILC gains scaled with it (the paper gives no
# gains for this task), a trial-2 torque beyond the tilt threshold, and a 1 s cost horizon so a torque is charged
# with the tilt it loses later. Trial 1 misses the goal (no tilt, 13.4 deg off). docs/wholearm_ilc.md, "Measured".
# Keys: ilcframe/wholearm/campaign/config.py (learner, controller, mismatch, trial, faults), wholearm.py
# (reference); docs/wholearm_ilc.md.
defaults:
  - /rig: two_finger
  - /object: regular_hexagon
  - /camera: default
  - /markers: default
  - /task: regular_hexagon       # the planner's task (conf/task) and settings (conf/planner)
  - /planner: uniform           # the search these results were measured with (conf/planner/uniform.yaml)
  - /schema/wholearm@learner: learner
  - /schema/wholearm@controller: controller
  - /schema/wholearm@mismatch: mismatch
  - /schema/wholearm@trial: trial
  - /schema/wholearm@faults: faults
  - /schema/wholearm@reference: reference
  - override /hydra/launcher: local_parallel   # `-m` sweeps run their jobs in parallel
  - _self_

experiment_name: wholearm_regular_hexagon
run_folder: wholearm_${task.name}   # trials/wholearm_<task>/: a campaign on a lab's own task is filed by it

campaign:
  n_trials: 17                  # the paper: trajectories followed at about trial 15

planner:                        # conf/planner/uniform.yaml, with this campaign's trial torques:
  reference:                    # tau_j = releasing end + fraction_j * min(width, width_cap) into the range
    trial1_fraction: 0.25       # trial 1: a quarter into the range (on the real, heavier object: too weak)
    trial2_fraction: 0.75       # trial 2: 0.3 N m harder than trial 1, past the real rig's tilt threshold (0.5, i.e.
                                # 0.15 N m, stays below it: the first secant then points to the sliding branch)

controller:                     # eq. 6 feedback of the velocity-controlled finger on the trial rig
  kP_Nm_per_rad: 50.0           # half the rig config's servo; still lags 0.8 deg in trial 1 (3 N m/rad as in the
  kD_Nms_per_rad: 2.0           # asymmetric campaign needs ~0.4 rad of lag or learned feedforward for the 1.2 N m)

learner:
  kLP: 8.0                      # N m/rad: kLP/kP = 0.16 and kLD/kLP = 2 as the paper's asymmetric gains on the
  kLD: 16.0                     # asymmetric campaign's servo (0.5, 1.0 on kP = 3): the same ~16 % per trial
  cost_horizon_s: 1.0           # J(t) averaged over [t, t + 1 s): the push at the tilt onset decides the orientation
                                # error for the rest of the trial (0, eq. 8: back to sliding from trial 10 on)
  max_step_Nm: 0.03             # a trust region on the torque step per trial (null: none, as in the paper)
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
