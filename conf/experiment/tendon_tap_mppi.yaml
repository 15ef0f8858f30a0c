# @package _global_
# Tendon-driven index finger (SPEC §3): 128 noisy taps under MPPI with the paper's settings (Section IV).
# The paper's MPPI "learning rate 0.01" has no counterpart in the path-integral update used here (step_size 1).
# Exploration noise, its correlation and the warm-up are not given by the paper (docs/tendon_finger.md).
defaults:
  - /tendon_finger: default
  - /schema/tendon@task: task
  - /schema/tendon@sim: sim
  - /schema/tendon@controller: mppi
  - _self_

experiment_name: tendon_tap

campaign:
  n_trials: 128
  divergence_factor: 1.0e6     # nothing is learned: trial-to-trial spread is noise, not divergence

controller:
  name: mppi
  q: [1.0e2, 1.0e2, 2.0e2, 0.0, 1.0, 10.0, 1, 1, 1, 1, 1, 1, 1]
  q_terminal: [5.0e2, 4.0e2, 5.5e2, 1.0e2, 0.0, 1.0e2, 1, 1, 1, 1, 1, 1, 1]
  r: 10.0                      # lambda = r nu^2 dt (path-integral relation)
