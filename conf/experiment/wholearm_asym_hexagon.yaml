# @package _global_
# Whole-arm manipulation of the asymmetric hexagon learned over trials (SPEC §1, seed 001 Section V): PD feedback +
# PD-type ILC on the velocity-controlled finger (eqs. 6-7), optimisation-based ILC on the torque-controlled finger
# (eqs. 8-9), the roles switching at the plan's control-mode switches, the object measured by the camera only.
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
  - /planner: default
  - override /hydra/launcher: local_parallel   # `-m` sweeps run their jobs in parallel
  - _self_

experiment_name: wholearm_asym_hexagon

campaign:
  n_trials: 17                  # paper: 17 trials

planner:                        # conf/planner/default.yaml, with this campaign's trial torques:
  reference:                    # tau_j = releasing end + fraction_j * min(width, width_cap) into the range
    trial1_fraction: 0.25       # trial 1: a quarter into the range (on the real, heavier object: too weak)
    trial2_fraction: 0.5        # trial 2: half way (eq. 9 needs two different torques)

controller:                     # eq. 6 feedback of the velocity-controlled finger on the trial rig
  kP_Nm_per_rad: 3.0            # compliant: the paper's point is that feedback alone cannot be made stiff enough;
  kD_Nms_per_rad: 0.12          # with kLP = 0.5 the PD-type ILC removes ~17 % of a static error per trial

reference:
  kind: plan                    # plan (the contact-state planner) | push (a planner-free slide along the palm)
  plan:
    file: null                  # a plan from `python -m ilcframe.plan task=...` (stem or .json); null: plan now
    cache_dir: trials/plans/cache   # plans made now are kept here, keyed by the configs and the planner's code
  push:                         # only for kind: push (a single-mode reference without the planner)
    velocity_finger: left
    travel_deg: -6.0
    hold_s: 0.2
    move_s: 1.0
    duration_s: 1.6
    dt_s: 0.01
    trial1_fraction: 0.5        # trial 1's torque: this far into the range from its gentler end (of min(width, cap))
    trial2_fraction: 0.3        # trial 2's (must differ)
    width_cap_Nm: 0.6
    gap_m: 1.0e-5
    return_travel_deg: null     # e.g. 6.0: the roles then swap and the right finger pushes back
    return_move_s: 0.8
    switch_hold_s: 0.25

learner:
  kLP: 0.5                      # paper (N m/rad)
  kLD: 1.0                      # paper (N m/rad)
  velocity_q_filter:
    cutoff_hz: null             # eq. 7 has no Q-filter
    order: 2
  kLT: 0.13                     # paper
  eps_J: 1.0e-3
  cost_horizon_s: 0.0           # 0: eq. 8's one-step cost (the paper); > 0: averaged over the next H seconds
  W_diag: [1.0, 1.0, 2.5e-3]    # 1/m^2, 1/m^2, 1/rad^2: 1 rad weighs like 5 cm
  torque_q_filter:
    cutoff_hz: 2.0              # zero-phase Q of eq. 9
    order: 2
  smoothing: trapezoidal        # the "Adams-Moulton" secant
  rel_floor: 1.0e-3
  eps_tau: 1.0e-12
  max_step_Nm: 0.01             # a trust region on the torque step per trial (null: none, as in the paper)
  dynamic_cost: window_mean
  dynamic_cost_lag_s: 0.3
  learn_caging: false
  secant_memory: last_distinct

mismatch:                       # the real rig against the planner's model
  object_mass_scale: 1.25       # 441 g instead of 353 g
  object_com_offset_m: [0.004, -0.003]
  tilt_offset_deg: 3.0          # 18 deg instead of 15 deg
  joint_viscous_Nms: [0.08, 0.08]
  joint_coulomb_Nm: [0.02, 0.02]
  torque_constant_scale: [0.85, 0.85]   # the motors deliver 15 % less than commanded
  marker_offset_m: [[0.0006, -0.0004], [-0.0005, 0.0003], [0.0003, 0.0005]]

trial:
  encoder_counts_per_rev: 131072
  camera_rate_hz: 25.0
  frame_decimation: 5           # every 5th frame in the MCAP log (5 Hz)
  goal_tol_position_m: 0.005
  goal_tol_orientation_deg: 2.0     # the task's goal tolerance (conf/task)

faults:
  workspace_x_m: [-0.16, 0.16]
  workspace_y_m: [-0.03, 0.25]
  max_deviation_m: 0.08          # the object is off the palm: dropped
  max_lost_s: 0.3
  inject:
    trials: []
    t_s: 1.0
    impulse_Ns: [0.0, 1.5]
