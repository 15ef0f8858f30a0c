# @package _global_
# Tendon-driven index finger (SPEC §3): 128 noisy taps under iLQG with the paper's settings (Section IV).
# Keys: ilcframe/tendon/campaign.py (task, sim), tendon_controllers.py (controller), models/tendon_params.py (finger).
defaults:
  - /tendon_finger: default
  - /schema/tendon@task: task
  - /schema/tendon@sim: sim
  - /schema/tendon@controller: ilqg
  - _self_

experiment_name: tendon_tap

campaign:
  n_trials: 128
  divergence_factor: 1.0e6     # nothing is learned: trial-to-trial spread is noise, not divergence

controller:
  name: ilqg
  q: [6.0e4, 1.0e2, 6.0075e4, 0.1, 0.1, 14.0, 0, 0, 0, 0, 0, 0, 0]
  q_terminal: [6.8e4, 1.23e4, 5.04e4, 0.0, 10.0, 50.0, 0, 0, 0, 0, 0, 0, 0]
  r: 2.0
