# @package _global_
# Whole-arm ILC on the paper's whole manipulation (issue 16; docs/wholearm_roll.md; SPEC §1, seed 001 Section V.B):
# the asymmetric hexagon rolled 63.8 deg from edge 4 onto edge 3 on the rig with the stop 20 mm left of the palm's
# centre (conf/rig/two_finger_stop_left.yaml, conf/task/asym_hexagon_roll.yaml: at least three control-mode swaps).
# The dynamic push and its quasi-static lead are learned as two constants (learner.push_constant: split), so the
# heavier real object can get a harder push than the lead's quasi-static range allows. Mismatch, servo and gains as
# wholearm_regular_hexagon_roll (not retuned). See docs/wholearm_roll.md for what was measured and what is missing.
defaults:
  - /rig: two_finger_stop_left
  - /object: asym_hexagon
  - /camera: default
  - /markers: default
  - /task: asym_hexagon_roll     # the planner's task (conf/task) and settings (conf/planner)
  - /planner: default
  - override /hydra/launcher: local_parallel   # `-m` sweeps run their jobs in parallel
  - _self_

experiment_name: wholearm_asym_hexagon_roll

campaign:
  n_trials: 17

planner:
  search:
    seed: 0
    max_time_s: 120.0
  reference:
    trial1_fraction: 0.25
    trial2_fraction: 0.5

controller:                     # servo, learner and mismatch as wholearm_regular_hexagon_roll (not retuned)
  kP_Nm_per_rad: 50.0
  kD_Nms_per_rad: 2.0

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
    trial1_fraction: 0.5
    trial2_fraction: 0.3
    width_cap_Nm: 0.6
    gap_m: 1.0e-5
    return_travel_deg: null     # e.g. 6.0: the roles then swap and the right finger pushes back
    return_move_s: 0.8
    switch_hold_s: 0.25

learner:
  kLP: 8.0
  kLD: 16.0
  velocity_q_filter:
    cutoff_hz: null             # eq. 7 has no Q-filter
    order: 2
  kLT: 0.13
  eps_J: 1.0e-3
  cost_horizon_s: 0.3
  W_diag: [1.0, 1.0, 2.5e-3]
  torque_q_filter:
    cutoff_hz: 2.0
    order: 2
  smoothing: trapezoidal
  rel_floor: 1.0e-3
  eps_tau: 1.0e-12
  max_step_Nm: 0.03
  dynamic_cost: window_mean
  dynamic_cost_lag_s: 0.3
  learn_caging: true
  secant_memory: last_distinct
  push_constant: split          # the push's constant learned apart from its quasi-static lead's

mismatch:
  object_mass_scale: 1.25
  object_com_offset_m: [0.004, -0.003]
  tilt_offset_deg: 3.0
  joint_viscous_Nms: [0.08, 0.08]
  joint_coulomb_Nm: [0.02, 0.02]
  torque_constant_scale: [0.85, 0.85]
  marker_offset_m: [[0.0006, -0.0004], [-0.0005, 0.0003], [0.0003, 0.0005]]

trial:
  encoder_counts_per_rev: 131072
  camera_rate_hz: 25.0
  frame_decimation: 5
  goal_tol_position_m: 0.005
  goal_tol_orientation_deg: 2.0

faults:
  workspace_x_m: [-0.16, 0.16]
  workspace_y_m: [-0.03, 0.25]
  max_deviation_m: 0.08
  max_lost_s: 0.3
  inject:
    trials: []
    t_s: 1.0
    impulse_Ns: [0.0, 1.5]
