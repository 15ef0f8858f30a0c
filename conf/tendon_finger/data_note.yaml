# The finger with shared/data/index_finger.md's first guess of the joint damping, b = (0.005, 0.003, 0.002) N m s/rad.
# With it the paper's MPPI and FBSDE weights cannot reach the tap's target even at their exact optimum (the PIP ends
# 0.125-0.16 rad short), which is why finger/default uses 0.3 x these values (docs/tendon_finger.md, "Joint damping").
# Try: python -m ilcframe experiment=tendon_tap_mppi tendon_finger=data_note
defaults:
  - default
  - _self_
damping_nms_per_rad: [0.005, 0.003, 0.002]
