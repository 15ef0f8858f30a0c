# ilcframe: the top-level config. Pick an experiment with `experiment=<name>` (conf/experiment/*.yaml);
# every key below can be overridden on the command line, e.g. `campaign.n_trials=30 learner.kLP=0.5`.
defaults:
  - _self_
  - experiment: wholearm_asym_hexagon

experiment_name: ???          # set by the experiment file
resume: null                  # python -m ilcframe resume=<run_dir> continues a stopped or killed run

campaign:
  n_trials: 12
  seed: 0
  tol: null                   # stop early when the primary metric <= tol
  divergence_factor: 10.0     # diverged when the primary metric > factor x trial 1's (or NaN/inf)
  fault_policy: continue      # continue | stop, after a failed trial (object dropped, ...)
  progress: true
  strict_code: false          # resume: refuse (true) or warn (false) when the code differs from the run's

hydra:
  run:
    dir: trials/${experiment_name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: trials/${experiment_name}/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  job_logging:
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] %(message)s'
    root:
      level: INFO
