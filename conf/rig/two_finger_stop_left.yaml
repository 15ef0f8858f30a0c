# The two-finger whole-arm rig with a stop on the floor (docs/planner_roll.md): conf/rig/two_finger.yaml
# (SPEC §1 defaults) plus a low fixed block, 10 mm high, whose right face is at x = 0 m. It pins the object's
# lower-left edge, so a push from the right finger rolls the object about its floor vertex instead of sliding it
# (the frictionless floor cannot resist the push), and it holds the next edge after a 60 deg roll: the task
# regular_hexagon_roll rolls the regular hexagon from its bottom edge onto the next one against it. The fingers
# do not collide with the environment (they are mounted over the palm), so the left link passes over the block.
# Units: SI, angles in degrees only where the key says so.
defaults:
  - /schema/wholearm@_here_: rig
  - _self_
name: two_finger_stop_left
left:
  limits_deg: [5.0, 175.0]     # mechanical stops (absolute link angle); the link would otherwise swing through the palm
right:
  limits_deg: [5.0, 175.0]
environment:              # fixed convex polygons, world frame, CCW (m); the palm is the floor between the joints
  stop: [[-0.04, 0.0], [-0.02, 0.0], [-0.02, 0.01], [-0.04, 0.01]]   # 20 x 10 mm block on the floor, right face at x = -0.02 m
