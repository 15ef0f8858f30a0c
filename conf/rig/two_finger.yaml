# The two-finger whole-arm rig (SPEC §1 "Rig", defaults where the paper is silent). Units: SI, angles in degrees
# only where the key says so. World frame in the tilted plate: x right, y up; gravity (0, -g cos(tilt_deg)).
# Finger joint angles are absolute link angles from +x, CCW positive; "left" is the finger at x = -0.10 m.
defaults:
  - /schema/wholearm@_here_: rig
  - _self_
name: two_finger
left:
  limits_deg: [5.0, 175.0]     # mechanical stops (absolute link angle); the link would otherwise swing through the palm
right:
  limits_deg: [5.0, 175.0]
