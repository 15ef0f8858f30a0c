# The 14-DoF five-finger hand of Chen & Naidu (2014), SPEC §2 Tables 1 and 2.
# Lengths m, masses kg, positions m in each finger's local frame (x along the extended finger, y to the palm side).
# Values the paper does not give are marked "assumed" (see docs/hand.md).
radius: 0.010                 # link cylinder radius R (SPEC eq. 21)
com_fraction: 0.5             # assumed: centre of mass at mid-link (uniform cylinder)
inertia_about: joint          # assumed: eq. 21's I_zz = m R^2/4 + m L^2/3 is about the proximal joint axis
gravity: [0.0, -9.81]         # assumed: gravity along -y of every finger's local frame, m/s^2
coupling_ratio: 0.6666666666666666   # assumed IK rule for 3-link fingers: q3 = (2/3) q2 (DIP/PIP coupling)
t0: 0.0
tf: 20.0
dt: 0.01                      # recorded signals and ILC feedforward, s
reference_dt: 0.005           # IK reference and LQ gain tables (linear interpolation), s
sim:                          # scipy solve_ivp for the plant (ilcframe/hand/chain_sim.py)
  method: BDF                 # implicit: the PID loops have poles near -240 1/s (explicit RK is stability-bound)
  rtol: 1.0e-5                # E to ~1e-6 relative, joint angles to ~1e-7 rad (vs rtol 1e-10)
  atol: 1.0e-7
plant:                        # the simulated plant equals the model unless an experiment says otherwise
  mass_scale: 1.0
  length_scale: 1.0
  viscous_friction: 0.0       # N·m·s/rad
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
