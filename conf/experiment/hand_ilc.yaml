# @package _global_
# The five-finger hand of Chen & Naidu (2014) (SPEC §2) repeating its 20 s grasp motion on a plant that differs from
# the controllers' model, with PD-type ILC feedforward on the joint torques (SPEC eq. 7 form) added to LQ tracking.
# Keys: ilcframe/hand/config.py (hand, controller) and ilcframe/hand/campaign.py (learner).
defaults:
  - /hand: chen_naidu2014
  - /schema/hand@controller: controller
  - /schema/hand@learner: learner
  - _self_

experiment_name: hand_ilc

campaign:
  n_trials: 10

hand:
  plant:                        # the "real" hand; the controllers know none of this
    mass_scale: 1.3             # every link 30 % heavier than modelled
    length_scale: 1.0
    viscous_friction: 0.002     # N m s/rad at every joint, unmodelled

controller:
  name: lq                      # lq | pid
learner:
  name: pd_type
