# @package _global_
# A tuning study of the toy's learning gain, as conf/experiment/tune_finger.yaml does for the finger.
defaults:
  - sweep_toy
  - _self_
hydra:
  sweeper:
    params:
      learner.gain: interval(0.05, 1.5)
    study:
      study_name: tune_toy
      storage: sqlite:///${hydra.sweep.dir}/study.db
      n_trials: 20
      n_jobs: 1
      sampler:
        _target_: optuna.samplers.TPESampler
        seed: 0
        n_startup_trials: 5
      objective:
        reduce: auc
