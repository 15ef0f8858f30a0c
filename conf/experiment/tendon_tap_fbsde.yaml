# @package _global_
# Tendon-driven index finger (SPEC §3): 128 noisy taps under the deep FBSDE with the paper's settings (Section IV).
# Needs the optional extra `deep` (torch). Training (10,000 iterations) happens once, before the first trial.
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
  name: fbsde
  dt: 0.02
  q:          [5.0, 10.0, 10.0, 0.1, 0.5, 0.5, 0, 0, 0, 0, 0, 0, 0]
  q_terminal: [5.0, 10.0, 10.0, 0.1, 0.5, 0.5, 0, 0, 0, 0, 0, 0, 0]
  r: 0.2
  hidden: 8                    # two stacked LSTM layers of 8 units
  layers: 2
  iterations: 10000
  learning_rate: 1.0e-3        # Adam
  batch_size: 128              # assumed (not given)
  grad_weight: 1.0
  terminal_weight: 1.0         # Pereira et al. 2019 terminal terms (docs/tendon_finger.md)
  seed: 0
  torch_threads: 1
  dtype: float64
  cache_dir: null              # e.g. trials/.cache/tendon_fbsde to reuse a trained network on resume
