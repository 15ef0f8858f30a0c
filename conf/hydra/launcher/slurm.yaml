# @package hydra.launcher
# Run sweep jobs on a SLURM cluster through submitit (pip install 'ilcframe[cluster]').
#   python -m ilcframe -m hydra/launcher=slurm hydra.launcher.partition=<yours> learner.kLP=0.2,0.5,1.0
# Each job writes its own resumable run dir under hydra.sweep.dir (put it on a shared filesystem).
defaults:
  - submitit_slurm

timeout_min: 120
cpus_per_task: 1
tasks_per_node: 1
mem_gb: 4
nodes: 1
partition: null
array_parallelism: 64
name: ilcframe_${experiment_name}
