# ilcframe: the top-level config. Pick an experiment with `experiment=<name>` (conf/experiment/*.yaml);
# every key below can be overridden on the command line, e.g. `campaign.n_trials=30 learner.kLP=0.5`.
defaults:
  - /schema/core@campaign: campaign   # ilcframe/config/campaign.py: the keys, their defaults and checks
  - _self_
  - experiment: wholearm_asym_hexagon
  - override hydra/sweeper: ilcframe   # -m sweeps resume, report and fail loudly (docs/sweeps.md)

experiment_name: ???          # set by the experiment file
run_folder: ${experiment_name}   # runs are filed under trials/<run_folder>/ (the whole-arm experiments: wholearm_<task>)
resume: null                  # python -m ilcframe resume=<run_dir> continues a stopped or killed run

# campaign (defaults in ilcframe/config/campaign.py; an experiment file sets its own n_trials):
#   n_trials: 12                trials to run; may be raised on resume
#   seed: 0                     trial k draws from SeedSequence(seed, spawn_key=(k,))
#   tol: null                   stop early when the primary metric <= tol
#   divergence_factor: 10.0     diverged when the primary metric > factor x trial 1's (or NaN/inf)
#   fault_policy: continue      continue | stop, after a failed trial (object dropped, ...)
#   progress: true              a progress bar on stderr
#   live: false                 true: a Foxglove WebSocket server streams the running trial (docs/plant_protocol.md)
#   live_port: 8765             ws://localhost:<live_port>; 0 picks a free port
#   live_decimation: 5          stream every n-th sample of the running trial
#   strict_code: false          resume: refuse (true) or warn (false) when the code differs from the run's

plant:                        # how to reach the plant (an experiment file adds what the plant is)
  remote: null                # HOST:PORT of `python -m ilcframe.plant serve ...`; null = the simulator in process
  retries: 0                  # re-sends of a trial whose plant was lost (timeout, disconnect) before the run stops
  timeout_s: 10.0             # longest silence from the plant during a trial (it sends a heartbeat every second)
  token: null                 # shared token a server not on localhost requires (or $ILCFRAME_PLANT_TOKEN)

hydra:
  run:
    dir: trials/${run_folder}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: trials/${run_folder}/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  job_logging:
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] %(message)s'
    root:
      level: INFO
