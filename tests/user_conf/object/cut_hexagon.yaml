# A lab's own object: the asymmetric hexagon of SPEC §1 with its vertex 1 cut off (a convex pentagon), lighter by
# the area removed. Only what differs from the object schema (ilcframe/wholearm/mechanics/layout.py) is set here.
defaults:
  - /schema/wholearm@_here_: object
  - _self_
name: cut_hexagon
vertices_m:               # object frame, m, counter-clockwise
  - [0.060, 0.000]
  - [-0.025, 0.050]
  - [-0.055, 0.010]
  - [-0.040, -0.040]
  - [0.020, -0.050]
mass_kg: 0.30
markers_m:
  - [0.025, 0.005]
  - [-0.020, 0.028]
  - [-0.012, -0.024]
rest_edge: 3              # resting on the edge from vertex 3 to vertex 4
