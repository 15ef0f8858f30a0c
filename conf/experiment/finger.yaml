# @package _global_
# One velocity-controlled finger (SPEC §1 rig, 0.15 m link, 7 N m limit) tracking a quintic joint trajectory
# under PD feedback plus PD-type ILC feedforward (SPEC eqs. 6-7), against gravity, joint friction and an unknown
# tip payload. Keys are documented in ilcframe/finger/campaign.py and ilcframe/finger/rig.py.
defaults:
  - /schema/finger@plant: plant
  - /schema/finger@task: task
  - /schema/finger@controller: controller
  - /schema/finger@learner: learner
  - /schema/finger@model: model
  - _self_
experiment_name: finger

campaign:
  n_trials: 15

learner:                       # eq. 7
  name: pd_type                # pd_type | p_type | norm_optimal (then set q_filter.cutoff_hz: null)
