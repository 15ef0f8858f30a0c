# @package _global_
# Tendon-driven index finger (SPEC §3): 128 noisy taps under MPPI with the paper's settings (Section IV).
# The paper's MPPI "learning rate 0.01" has no counterpart in the path-integral update used here (step_size 1).
# Exploration noise, its correlation and the warm-up are not given by the paper (docs/tendon_finger.md).
defaults:
  - /tendon_finger: default
  - _self_

experiment_name: tendon_tap

campaign:
  n_trials: 128
  divergence_factor: 1.0e6     # nothing is learned: trial-to-trial spread is noise, not divergence

task:
  theta0_deg: [150.0, 90.0, 18.0]
  target_deg: [210.0, 45.0, 15.0]
  duration_s: 0.42
  success_tol_rad: 0.1

sim:
  substeps: 1

controller:
  name: mppi
  dt: 0.01
  q:          [1.0e2, 1.0e2, 2.0e2, 0.0, 1.0, 10.0, 1, 1, 1, 1, 1, 1, 1]
  q_terminal: [5.0e2, 4.0e2, 5.5e2, 1.0e2, 0.0, 1.0e2, 1, 1, 1, 1, 1, 1, 1]
  r: 10.0                      # lambda = r nu^2 dt (path-integral relation)
  horizon: 20
  n_samples: 2000
  noise_std: 0.3               # nu, N (assumed)
  noise_correlation: 0.9       # AR(1) along the horizon (assumed)
  step_size: 1.0
  iterations: 1                # per control step
  warmup_iterations: 100       # planned once from the known start state before the tap
  warmup_seed: 0
  rollout_dtype: float32
