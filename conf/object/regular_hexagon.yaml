# Regular hexagon of the paper's second experiment (SPEC §1 default: side 0.050 m; 353 g, uniform density).
# Object frame at the centre, vertex 0 on +x; vertices at radius 0.05 m every 60 deg (m, CCW).
defaults:
  - /schema/wholearm@_here_: object
  - _self_
name: regular_hexagon
vertices_m:
  - [0.050, 0.0]
  - [0.025, 0.0433012702]
  - [-0.025, 0.0433012702]
  - [-0.050, 0.0]
  - [-0.025, -0.0433012702]
  - [0.025, -0.0433012702]
markers_m:                # asymmetric layout so the camera can resolve the orientation of a symmetric body
  - [0.022, 0.010]
  - [-0.018, 0.022]
  - [0.002, -0.026]
rest_edge: 4              # resting on the bottom edge (vertex 4 to vertex 5)
