# Asymmetric hexagon of the paper's first experiment (SPEC §1 default vertices; 353 g, uniform density).
# Object frame: the frame the vertices are given in (m, CCW). The pose (x, y, theta) is that frame's pose.
defaults:
  - /schema/wholearm@_here_: object
  - _self_
name: asym_hexagon
vertices_m:
  - [0.060, 0.000]
  - [0.035, 0.045]
  - [-0.025, 0.050]
  - [-0.055, 0.010]
  - [-0.040, -0.040]
  - [0.020, -0.050]
markers_m:                # three 5 mm markers in an asymmetric layout on the face (camera)
  - [0.025, 0.015]
  - [-0.020, 0.028]
  - [-0.012, -0.024]
rest_edge: 4              # default start: resting on the edge from vertex 4 to vertex 5
