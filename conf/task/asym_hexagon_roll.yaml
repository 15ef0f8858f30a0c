# Asymmetric hexagon (SPEC §1 vertices, 353 g) ROLLED about a floor vertex onto its next edge: 63.8 deg
# counter-clockwise about vertex 4, from edge 4 onto edge 3, on the rig with the stop moved 20 mm left
# (conf/rig/two_finger_stop_left.yaml; docs/wholearm_roll.md). The object starts on edge 4 with edge 3 0.6 mm right
# of the stop's top corner (-0.02, 0.01); the stop takes the push's horizontal component, so the right finger turns
# the object about vertex 4 (which slides right along under the push while edge 3 slides over the corner) instead of
# sliding it along the frictionless floor. The object lands on edge 3 with edge 2 against the stop's corner: origin
# x = 0.0128 m (solved from the geometry: edge 2 meets (-0.02, 0.01) there). The paper's plan swaps the control
# modes three times; so must this one. The default planner plans it for 18 of 20 seeds (docs/wholearm_roll.md).
# Lengths m, angles deg as named.
defaults:
  - /schema/wholearm@_here_: task
  - _self_
name: asym_hexagon_roll
rig: two_finger_stop_left
object: asym_hexagon
initial:
  x_m: 0.0184
goal:
  rest_edge: 3             # the next edge: a 63.8 deg counter-clockwise roll about vertex 4
  x_m: 0.0128
  min_swaps: 3             # the paper's seed-001 plan: three swaps
