# @package _global_
# As tendon_tap_fbsde with the PIP and DIP angle weights x5. With the finger's assumed damping the optimum of the
# paper's weights (computed by iLQG) ends 0.16 rad short on the PIP; with these 0.03 rad (docs/tendon_finger.md).
defaults:
  - tendon_tap_fbsde
  - _self_

controller:
  q:          [5.0, 50.0, 50.0, 0.1, 0.5, 0.5, 0, 0, 0, 0, 0, 0, 0]
  q_terminal: [5.0, 50.0, 50.0, 0.1, 0.5, 0.5, 0, 0, 0, 0, 0, 0, 0]
