# @package hydra.sweeper
# The default sweeper of `python -m ilcframe -m ...`: Hydra's grid (key=a,b products), resumable. Re-running the
# same command with the same hydra.sweep.dir skips finished jobs, resumes killed ones from their ledger and extends
# finished ones when campaign.n_trials was raised; sweep.json in the sweep dir lists every job (docs/sweeps.md).
_target_: hydra_plugins.ilcframe_sweepers.ResumableGridSweeper
max_batch_size: null     # jobs per launch call (null: all at once)
params: null             # key: "a,b,c" sweeps, as hydra.sweeper.params of Hydra's basic sweeper
