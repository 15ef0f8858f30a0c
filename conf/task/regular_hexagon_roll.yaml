# Regular hexagon (side 0.05 m) ROLLED about a floor vertex onto its next edge, 60 deg counter-clockwise, on the
# rig with a stop (conf/rig/two_finger_stop.yaml; docs/planner_roll.md). The object starts on its bottom edge
# (edge 4) with its lower-left edge (edge 3) 0.6 mm from the stop's top corner; the stop pins that edge, so the
# right finger can turn the object about vertex 4 (which slides right under the push) instead of sliding it
# along the frictionless floor. Past 30 deg the centre of mass crosses over vertex 4 and gravity turns it on;
# the object lands on edge 3 with edge 2 against the stop corner: the origin then lies h cot(60 deg) + s / 2 =
# 0.0308 m from the stop face. (On the default rig this roll is out of reach: docs/planner.md.) Lengths m,
# angles deg as named.
defaults:
  - /schema/wholearm@_here_: task
  - _self_
name: regular_hexagon_roll
rig: two_finger_stop
object: regular_hexagon
initial:
  x_m: 0.0314
goal:
  rest_edge: 3             # the next edge: a 60 deg counter-clockwise roll about vertex 4
  x_m: 0.0308
  min_swaps: 1
