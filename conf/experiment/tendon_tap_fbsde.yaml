# @package _global_
# Tendon-driven index finger (SPEC §3): 128 noisy taps under the deep FBSDE with the paper's settings (Section IV).
# Needs the optional extra `deep` (torch). Training (10,000 iterations) happens once, before the first trial.
defaults:
  - /tendon_finger: default
  - /schema/tendon@task: task
  - /schema/tendon@sim: sim
  - /schema/tendon@controller: fbsde
  - _self_

experiment_name: tendon_tap

campaign:
  n_trials: 128
  divergence_factor: 1.0e6     # nothing is learned: trial-to-trial spread is noise, not divergence

controller:
  name: fbsde
  dt: 0.02
  q: [5.0, 10.0, 10.0, 0.1, 0.5, 0.5, 0, 0, 0, 0, 0, 0, 0]
  q_terminal: [5.0, 10.0, 10.0, 0.1, 0.5, 0.5, 0, 0, 0, 0, 0, 0, 0]
  r: 0.2
