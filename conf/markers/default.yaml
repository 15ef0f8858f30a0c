# Three circular markers on the object's face (SPEC §1), object frame (m). The triangle is scalene (sides 35,
# 52, 58 mm) so every wrong marker assignment misfits by >= 13 mm: the orientation is unambiguous over the full
# circle. Every marker lies >= 18 mm inside both the asymmetric and the regular hexagon of SPEC §1.
radius_m: 0.005
face_height_m: 0.010            # the marker face above the plate (object thickness)
positions_obj_m:
  - [0.030, -0.008]
  - [-0.020, 0.022]
  - [0.000, -0.026]
polarity: auto                  # dark | bright (white or retro-reflective dots) | auto: decided per frame
