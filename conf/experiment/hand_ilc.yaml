# @package _global_
# The five-finger hand of Chen & Naidu (2014) (SPEC §2) repeating its 20 s grasp motion on a plant that differs from
# the controllers' model, with ILC feedforward on the joint torques added to LQ tracking: by default the
# inertia-weighted PD-type law (SPEC eq. 7 form); learner.name=norm_optimal (inverse_model, steepest_descent, ...)
# picks another registered law (for the lifted laws name fewer fingers, e.g. hand.active=[index]).
# Keys: ilcframe/hand/config.py (hand, controller), ilcframe/hand/campaign.py and ilc_model.py (learner).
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
  name: pd_type_inertia         # gains and the gain matrix: ilcframe/hand/ilc_model.py (PDTypeInertiaConfig)
