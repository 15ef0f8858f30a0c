# @package hydra.launcher
# Parallel sweep jobs on this machine's cores (hydra-joblib-launcher); same as hydra/launcher=joblib with
# one worker per core.
defaults:
  - joblib

n_jobs: -1
backend: loky
