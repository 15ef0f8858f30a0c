# Regular hexagon (SPEC §1, the paper's second object, side 0.05 m): slide it left until its upper-left edge lies
# on the left finger (velocity-controlled first), then tilt it counter-clockwise 13.4 deg about its lower left
# vertex on the floor: the edge-edge contact hands the velocity role to the right finger by the rank rule (one
# swap); the right finger turns the object over onto the left one, which holds it in torque mode. (A full roll
# onto the next edge is out of this rig's reach: docs/planner.md.) Lengths m, angles deg as named.
defaults:
  - /schema/wholearm@_here_: task
  - _self_
name: regular_hexagon
rig: two_finger
object: regular_hexagon
goal:
  x_m: -0.0194
  tilt_deg: 13.4           # > 0: counter-clockwise about the edge's first vertex (v4)
  min_swaps: 1
