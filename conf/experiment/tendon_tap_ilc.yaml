# @package _global_
# Tendon-driven index finger (SPEC §3) learning the tap across trials: the plant's moment arms are 20 % larger than
# the model's; iLQG (paper settings) plans on the model once, and a norm-optimal ILC law improves the tendon-command
# feedforward from trial to trial. Keys: ilcframe/tendon/ilc.py (plant, ilc), tendon_controllers.py.
defaults:
  - /tendon_finger: default
  - _self_

experiment_name: tendon_tap_ilc

campaign:
  n_trials: 20

plant:
  moment_arm_scale: 1.2        # 20 % moment-arm mismatch between plant and model

task:
  theta0_deg: [150.0, 90.0, 18.0]
  target_deg: [210.0, 45.0, 15.0]
  duration_s: 0.42
  success_tol_rad: 0.1

sim:
  substeps: 1

controller:
  name: ilqg
  dt: 0.01
  q:          [6.0e4, 1.0e2, 6.0075e4, 0.1, 0.1, 14.0, 0, 0, 0, 0, 0, 0, 0]
  q_terminal: [6.8e4, 1.23e4, 5.04e4, 0.0, 10.0, 50.0, 0, 0, 0, 0, 0, 0, 0]
  r: 2.0
  max_iter: 200
  tol_rel: 1.0e-7
  accept_ratio: 0.1
  feedback: true

ilc:
  feedback_gain: 1.0           # gamma: the iLQG gains act during learning
  gain: 1.0                    # beta, step of the norm-optimal update
  error_weight: 1.0            # Qe on the joint-angle tracking error, every sample
  terminal_weight: 50.0        # extra Qe on the final sample
  input_weight: 1.0e-4         # s, N^-2: penalty on the feedforward change
