# Tendon-driven index finger (SPEC §3), parameters from shared/data/index_finger.md.
# Sources: Theodorou, Todorov & Valero-Cuevas, ACC 2011 (Table I, eqs. 18-29); Valero-Cuevas, Zajac & Burgar 1998.
# Values marked "assumed" are given by neither source. Schema: ilcframe.tendon.params.FingerParams.
# Tendon order: FDP, FDS, EC, EI, RI, UI, LU. Joint order: MCP, PIP, DIP.
link_lengths_m: [0.0508, 0.0254, 0.01905]   # proximal, middle, distal phalanx (ACC 2011)
masses_kg: [0.05, 0.04, 0.03]                # point masses at the distal end of each link; no gravity
damping_nms_per_rad: [0.0015, 0.0009, 0.0006] # assumed viscous joint damping b: 0.3 x the data note's guess
                                             # (finger/data_note; why: docs/tendon_finger.md, "Joint damping")
tau_s: 0.04                                  # tendon-tension activation time constant
sigma: 0.1                                   # Brownian noise on the tensions, N/sqrt(s)
u_min_n: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] # tendons only pull
u_max_n: [143.5, 127.8, 48.7, 39.2, 145.6, 56.0, 12.6]  # assumed: f0 = PCSA x 35 N/cm^2 (Valero-Cuevas 1998)
moment_arms: constant                        # constant | posture
moment_arms_mm:                              # ACC 2011 at theta = 0, + = flexion
  - [8.32, 9.56, -8.30, -8.82, 5.62, 18.76, 4.21]   # MCP
  - [5.76, 4.13, -2.52, -2.52, 0.00, -1.70, -8.30]  # PIP
  - [3.96, 0.00, -0.94, -0.94, 0.00, -1.88, -5.84]  # DIP
posture:                                     # ACC 2011 Table I (mm), used when moment_arms: posture
  fdp_d: [8.32, 5.76, 3.96]
  fdp_y: [8.32, 7.5, 2.97]                   # DIP value assumed (the source row is misprinted)
  fds_d: [9.56, 4.13]
  fds_y: [8.14, 6.73]
  ec_r: 8.30
  ei_r: 8.82
  es_r: 2.92
  te_r: 1.88
  rb_b: 2.54
  rb_h: -0.47
  ub_b: 1.70
  ub_h: 0.57
  ri_b: 5.62
  ri_h: -1.29
  ui_b: 18.76
  ui_h: -8.16
  lu_b: 12.53
  lu_h: -2.17
extensor_weights: [0.5, 0.25, 0.25]          # assumed extensor-mechanism weights w1, w2, w3
mcp_offset_deg: 180.0                        # assumed: posture-dependent MCP arms evaluated at theta1 - 180 deg
moment_arm_scale: 1.0                        # multiplies all moment arms (model-mismatch studies)
