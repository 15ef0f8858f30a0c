# @package hydra.sweeper
# The sweeper of `python -m ilcframe -m ...` (docs/sweeps.md). Re-running the same command with the same
# hydra.sweep.dir (or resume=<sweep_dir>) skips finished jobs, resumes killed ones from their ledger and extends
# finished ones when campaign.n_trials was raised; sweep.json in the sweep dir lists every job.
#   study: null   the grid of key=a,b overrides (and of params below), as Hydra's basic sweeper
#   study: {...}  an Optuna tuning study over params (interval(a, b), tag(log, interval(a, b)), choice(...)),
#                 stored in SQLite; see conf/experiment/tune_finger.yaml
_target_: hydra_plugins.ilcframe_sweepers.IlcframeSweeper
max_batch_size: null     # grid: jobs per launch call (null: all at once)
params: null             # key: "a,b,c" (grid) or key: interval(a, b) (study)
study: null
