# @package _global_
# Tendon-driven index finger (SPEC §3) learning the tap across trials: the plant's moment arms are 20 % larger than
# the model's; iLQG (paper settings) plans on the model once, and a norm-optimal ILC law improves the tendon-command
# feedforward from trial to trial. Keys: ilcframe/tendon/ilc.py (plant, ilc), tendon_controllers.py.
defaults:
  - /tendon_finger: default
  - /schema/tendon@task: task
  - /schema/tendon@sim: sim
  - /schema/tendon@ilc: ilc
  - /schema/tendon@plant: plant
  - /schema/tendon@controller: ilqg
  - _self_

experiment_name: tendon_tap_ilc

campaign:
  n_trials: 20

controller:
  name: ilqg
  q: [6.0e4, 1.0e2, 6.0075e4, 0.1, 0.1, 14.0, 0, 0, 0, 0, 0, 0, 0]
  q_terminal: [6.8e4, 1.23e4, 5.04e4, 0.0, 10.0, 50.0, 0, 0, 0, 0, 0, 0, 0]
  r: 2.0
