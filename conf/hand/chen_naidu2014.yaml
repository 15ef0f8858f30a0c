# The 14-DoF five-finger hand of Chen & Naidu (2014), SPEC §2 Tables 1 and 2.
# Lengths m, masses kg, positions m in each finger's local frame (x along the extended finger, y to the palm side).
# Values the paper does not give are marked "assumed" (see docs/hand.md).
defaults:
  - /schema/hand@_here_: hand
  - _self_
fingers:
  thumb:
    lengths: [0.040, 0.040]
    masses: [0.043, 0.031]
    tip_start: [0.035, 0.060]
    tip_end: [0.0495, 0.060]
    q_min_deg: [0.0, -80.0]
    q_max_deg: [90.0, 0.0]
    translate: [0.0, 0.0, 0.0]   # assumed: the thumb base is the global origin (Table 2 gives no d_t)
    rotate_x_deg: 90.0           # Table 2: rotating 90 deg (read as about the global x axis)
    rotate_y_deg: 45.0           # Table 2: rotating 45 deg (read as about the global y axis, applied second)
    elbow: 0                     # choose the branch inside the limits (q2 < 0)
  index:
    lengths: [0.040, 0.040, 0.030]
    masses: [0.045, 0.025, 0.017]
    tip_start: [0.065, 0.080]
    tip_end: [0.010, 0.060]
    q_min_deg: [0.0, 0.0, 0.0]
    q_max_deg: [90.0, 110.0, 80.0]
    translate: [0.035, 0.0, 0.0]
  middle:
    lengths: [0.044, 0.044, 0.033]
    masses: [0.050, 0.028, 0.017]
    tip_start: [0.065, 0.080]
    tip_end: [0.005, 0.060]
    q_min_deg: [0.0, 0.0, 0.0]
    q_max_deg: [90.0, 110.0, 80.0]
    translate: [0.040, 0.0, -0.020]
  ring:
    lengths: [0.040, 0.040, 0.030]
    masses: [0.041, 0.023, 0.014]
    tip_start: [0.065, 0.080]
    tip_end: [0.010, 0.060]
    q_min_deg: [0.0, 0.0, 0.0]
    q_max_deg: [90.0, 110.0, 80.0]
    translate: [0.035, 0.0, -0.040]
  little:
    lengths: [0.038, 0.038, 0.030]
    masses: [0.041, 0.023, 0.014]
    tip_start: [0.055, 0.080]
    tip_end: [0.020, 0.060]
    q_min_deg: [0.0, 0.0, 0.0]
    q_max_deg: [90.0, 110.0, 80.0]
    translate: [0.025, 0.0, -0.060]
