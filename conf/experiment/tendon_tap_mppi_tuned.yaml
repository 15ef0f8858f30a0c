# @package _global_
# As tendon_tap_mppi with the PIP and DIP angle weights x5 (running and terminal). With the finger's assumed
# damping (data/index_finger.md) even the exact receding-horizon optimum of the paper's weights ends 0.15 rad
# short on the PIP; with these it ends within 0.04 rad (docs/tendon_finger.md).
defaults:
  - tendon_tap_mppi
  - _self_

controller:
  q:          [1.0e2, 5.0e2, 1.0e3, 0.0, 1.0, 10.0, 1, 1, 1, 1, 1, 1, 1]
  q_terminal: [5.0e2, 2.0e3, 2.75e3, 1.0e2, 0.0, 1.0e2, 1, 1, 1, 1, 1, 1, 1]
