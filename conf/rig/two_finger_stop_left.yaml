# The two-finger whole-arm rig with a stop on the floor (docs/planner_roll.md): conf/rig/two_finger.yaml
# (SPEC §1 defaults) plus a low fixed block, 10 mm high, whose right face is at x = 0 m. It pins the object's
# lower-left edge, so a push from the right finger rolls the object about its floor vertex instead of sliding it
# (the frictionless floor cannot resist the push), and it holds the next edge after a 60 deg roll: the task
# regular_hexagon_roll rolls the regular hexagon from its bottom edge onto the next one against it. The fingers
# do not collide with the environment (they are mounted over the palm), so the left link passes over the block.
# Units: SI, angles in degrees only where the key says so.
name: two_finger_stop_left
tilt_deg: 15.0            # plate tilt from the vertical plane (SPEC default)
g_mps2: 9.81
tau_limit_Nm: 7.0         # motor torque limit (paper)
left:
  joint_m: [-0.10, 0.0]   # joint axes 0.20 m apart (paper)
  length_m: 0.15          # finger length (paper)
  width_m: 0.020
  polygon_m: null         # null: rectangle [0, length] x [-width/2, width/2] in the link frame
  mass_kg: 0.08
  com_m: null             # null: link polygon centroid
  inertia_kgm2: 5.0e-3    # rotor + link about the joint
  viscous_Nms: 0.05
  coulomb_Nm: 0.0
  torque_constant_scale: 1.0   # actual / nominal motor torque constant (a plant mismatch knob)
  limits_deg: [5.0, 175.0]     # mechanical stops (absolute link angle); the link would otherwise swing through the palm
right:
  joint_m: [0.10, 0.0]
  length_m: 0.15
  width_m: 0.020
  polygon_m: null
  mass_kg: 0.08
  com_m: null
  inertia_kgm2: 5.0e-3
  viscous_Nms: 0.05
  coulomb_Nm: 0.0
  torque_constant_scale: 1.0
  limits_deg: [5.0, 175.0]
environment:              # fixed convex polygons, world frame, CCW (m); the palm is the floor between the joints
  floor: [[-0.09, -0.02], [0.09, -0.02], [0.09, 0.0], [-0.09, 0.0]]
  stop: [[-0.04, 0.0], [-0.02, 0.0], [-0.02, 0.01], [-0.04, 0.01]]   # 20 x 10 mm block on the floor, right face at x = -0.02 m
servo:                    # velocity-controlled mode: u = kP e + kD edot + tau_ff, saturated at tau_limit (eq. 6)
  kP_Nm_per_rad: 100.0
  kD_Nms_per_rad: 1.0
  coulomb_smoothing_radps: 1.0e-3
physics:
  dt_s: 1.0e-3            # 1 kHz physics; rig.step(dt) runs dt / dt_s Pymunk steps
  iterations: 20
  collision_slop_m: 1.0e-4
  collision_bias: 0.0017970102999144342   # Pymunk's default, 0.9^60
  friction: 0.0           # frictionless everywhere (paper: Teflon)
  elasticity: 0.0
mechanics:                # the quasi-static model used by the planner (contacts, eq. 1, eqs. 2-3)
  contact_tol_m: 5.0e-4
  force_margin_N: 0.01    # "f_n > 0" of eq. 2 means f_n >= this
  force_cap_N: 1000.0
  lp_backend: clarabel    # clarabel (direct, fast) | cvxpy (reference)
  cvxpy_solver: CLARABEL  # CLARABEL | HIGHS
  limit_velocity_finger: false
  max_condition: 1.0e6
  max_contacts: 10
