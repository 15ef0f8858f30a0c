# A lab's own task on its own object: rest cut_hexagon on its edge 3 (the hexagon's bottom edge), then tilt it
# clockwise about vertex 4 on the floor, the right finger guiding and the left pushing (as task asym_hexagon).
defaults:
  - /schema/wholearm@_here_: task
  - _self_
name: cut_hexagon_tilt
rig: two_finger           # the package's rig (conf/rig/two_finger.yaml)
object: cut_hexagon       # this directory's object/cut_hexagon.yaml
initial:
  rest_edge: 3
goal:
  rest_edge: 3
  x_m: 0.0118
  tilt_deg: -13.26
  min_swaps: 1
