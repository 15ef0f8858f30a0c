# @package _global_
# Tendon-driven index finger (SPEC §3): 128 noisy taps under iLQG with the paper's settings (Section IV).
# Keys: ilcframe/tendon/campaign.py (task, sim), tendon_controllers.py (controller), models/tendon_params.py (finger).
defaults:
  - /tendon_finger: default
  - _self_

experiment_name: tendon_tap

campaign:
  n_trials: 128
  divergence_factor: 1.0e6     # nothing is learned: trial-to-trial spread is noise, not divergence

task:
  theta0_deg: [150.0, 90.0, 18.0]   # 5pi/6, pi/2, pi/10
  target_deg: [210.0, 45.0, 15.0]   # 7pi/6, pi/4, pi/12
  duration_s: 0.42
  success_tol_rad: 0.1

sim:
  substeps: 1                  # plant steps per control step (1 = the paper's discrete-time model)

controller:
  name: ilqg
  dt: 0.01
  # Q, Q_T diagonals over (theta_1..3, thetadot_1..3, F_1..7); R = r I_7
  q:          [6.0e4, 1.0e2, 6.0075e4, 0.1, 0.1, 14.0, 0, 0, 0, 0, 0, 0, 0]
  q_terminal: [6.8e4, 1.23e4, 5.04e4, 0.0, 10.0, 50.0, 0, 0, 0, 0, 0, 0, 0]
  r: 2.0
  max_iter: 200
  tol_rel: 1.0e-7
  accept_ratio: 0.1            # the paper's "learning rate 0.1" (undefined there), read as the line-search Armijo ratio
  feedback: true
