# @package _global_
# Tune the finger campaign's learning gains and Q-filter cut-off (eq. 7) with a TPE study:
#   python -m ilcframe -m experiment=tune_finger hydra.sweep.dir=trials/tune_finger/a
# Each study trial is a finger campaign of campaign.n_trials trials; the objective is the area under its
# convergence curve (RMS joint error summed over trials), so gains that converge fast and far win.
defaults:
  - finger
  - _self_

campaign:
  n_trials: 8
  progress: false

hydra:
  sweep:
    dir: trials/tune_finger/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      learner.kLP: interval(0.05, 2.0)
      learner.kLD: interval(0.0, 3.0)
      learner.q_filter.cutoff_hz: interval(1.0, 20.0)
    study:
      study_name: tune_finger
      storage: sqlite:///${hydra.sweep.dir}/study.db   # the study lives with its run dirs
      n_trials: 20              # the study's total, counted across resumes
      n_jobs: 1                 # study trials per batch (parallel with a parallel launcher)
      direction: minimize
      sampler:
        _target_: optuna.samplers.TPESampler
        seed: 0                 # the study's draws are reproducible from a fresh start
        n_startup_trials: 5     # random draws before TPE models the objective
      objective:
        metric: null            # null = the experiment's primary metric (rms_joint_error_rad)
        reduce: auc             # last | min | mean | auc (area under the convergence curve)
        diverged: null          # value told for a diverged run; null = the study trial fails
