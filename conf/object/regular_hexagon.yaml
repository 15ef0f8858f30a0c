# Regular hexagon of the paper's second experiment (SPEC §1 default: side 0.050 m; 353 g, uniform density).
# Object frame at the centre, vertex 0 on +x; vertices at radius 0.05 m every 60 deg (m, CCW).
name: regular_hexagon
vertices_m:
  - [0.050, 0.0]
  - [0.025, 0.0433012702]
  - [-0.025, 0.0433012702]
  - [-0.050, 0.0]
  - [-0.025, -0.0433012702]
  - [0.025, -0.0433012702]
mass_kg: 0.353
com_m: null
inertia_kgm2: null
markers_m:                # asymmetric layout so the camera can resolve the orientation of a symmetric body
  - [0.022, 0.010]
  - [-0.018, 0.022]
  - [0.002, -0.026]
marker_radius_m: 0.005
rest_edge: 4              # resting on the bottom edge (vertex 4 to vertex 5)
rest_x_m: 0.0
