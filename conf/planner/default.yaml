# The contact-state planner (SPEC §1 "Planner"; docs/planner.md). Angles in degrees where the key says so.
name: default
search:                    # phase 1: randomized subgoal network
  seed: 0
  max_subgoals: 400
  max_expansions: 3000
  max_time_s: 30.0
  step_deg: 0.5            # theta_V step of a motion
  event_tol_deg: 1.0e-4    # bisection tolerance of contact events
  travel_min_deg: 2.0      # random travel of a motion
  travel_max_deg: 40.0
  goal_bias: 0.2           # probability of expanding the subgoal nearest the goal
  tie_break: keep          # eqs. 4-5 ties: keep | left | right | more_contacts | search (draw either finger)
  penetration_tol_m: 1.0e-5
  duplicate_tol: 1.0e-4
  tries_per_expansion: 8
  torque_held_motions: false   # 3-contact motions at the exact equilibrium torque (fragile open loop)
  sim_probability: 0.25    # share of simulated dynamic pushes / caging releases (Pymunk look-ahead)
  caging_probability: 0.6  # ... of which releases, where gravity can turn the object about one vertex
  push_min_Nm: 0.05
  push_max_Nm: 1.0
  release_max_Nm: 0.3
  sim_move_max_deg: 10.0
  sim_max_settle_s: 1.5
reference:                 # phase 2: references on the task's time grid
  hold_after_switch_s: 0.25
  final_hold_s: 0.2
  min_segment_s: 0.3
  object_rotation_weight: 1.0
  trial1_fraction: 0.5     # tau_1 = releasing end + 0.5 * min(width, width_cap) into the range
  trial2_fraction: 0.3
  width_cap_Nm: 0.6
  trial2_offset_Nm: 0.05
  caging_margin_Nm: 0.02
  dynamic_lead_s: 0.5
  prefer_caging: true
  caging_min_rate_radps: 0.05
  caging_min_s: 0.1
