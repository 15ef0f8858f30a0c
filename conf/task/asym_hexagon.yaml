# Asymmetric hexagon (SPEC §1, the paper's first object): slide it left until its upper-left edge lies on the left
# finger (velocity-controlled, the paper's initial assignment), then tilt it clockwise 13.26 deg about its lower
# right vertex on the floor. The edge-edge contact on the left finger makes rank(G_C) = 3 with the left finger
# velocity-controlled and 2 with the right one, so the rank rule (eqs. 4-5) swaps the roles: the right finger
# guides the tilt, the left one pushes in torque mode. (A full 60 deg roll onto the next edge is out of reach of
# this rig's 0.15 m fingers for this 0.1 m object: see docs/planner.md.) Lengths m, angles deg as named.
defaults:
  - /schema/wholearm@_here_: task
  - _self_
name: asym_hexagon
rig: two_finger            # conf/rig/<rig>.yaml
object: asym_hexagon       # conf/object/<object>.yaml
goal:                      # G_goal: resting pose on rest_edge at x_m, turned by tilt_deg about the edge's end vertex
  x_m: 0.0118
  tilt_deg: -13.26         # < 0: clockwise about the edge's second vertex (v5), which stays on the floor
  min_swaps: 1             # the learning campaign needs both controllers in both roles
