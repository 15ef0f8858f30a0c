# @package _global_
# The five-finger hand of Chen & Naidu (2014) (SPEC §2) repeating its 20 s grasp motion on a plant that differs from
# the controllers' model, with PD-type ILC feedforward on the joint torques (SPEC eq. 7 form) added to LQ tracking.
# Keys: ilcframe/hand/config.py (hand, controller) and ilcframe/hand/campaign.py (learner).
defaults:
  - /hand: chen_naidu2014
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
  alpha: 10.0                   # exponential weight of eq. 13 (0: the original LQ)
  r_scale: 0.03333333333333333  # R = I/30
  q_layout: stacked             # SPEC's Q applied to x = [q; qd] as written
  reference_input: qdd          # none: eqs. 6-20 literally (u penalised); qdd: u - qdd_d penalised (docs/hand.md)

learner:
  name: pd_type
  gain_matrix: inertia          # L(t) = M(q_d(t)) (kLP, kLD in 1/s^2); identity: eq. 7 literally (N m/rad)
  kLP: 400.0                    # ~ half the LQ loop's position gain: halves the low-frequency error per trial
  kLD: 2000.0                   # kLP/(p dt): the learning zero on the slow closed-loop pole p = 20 1/s
  q_filter_cutoff_hz: null      # zero-phase Butterworth Q-filter; null = none
  q_filter_order: 2
