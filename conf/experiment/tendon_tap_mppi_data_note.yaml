# @package _global_
# As tendon_tap_mppi (the paper's MPPI settings) on the finger with the data note's first guess of the joint
# damping (finger/data_note, 3.3 x the default): the sensitivity case. There the exact optimum of the paper's
# weights ends 0.15 rad short on the PIP, and so does MPPI (docs/tendon_finger.md, "Joint damping").
defaults:
  - tendon_tap_mppi
  - override /tendon_finger: data_note
  - _self_
