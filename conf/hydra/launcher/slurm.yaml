# @package hydra.launcher
# Run sweep jobs on a SLURM cluster through submitit (pip install 'ilcframe[cluster]'); docs/sweeps.md.
#   python -m ilcframe -m hydra/launcher=slurm hydra.launcher.partition=<yours> \
#       hydra.sweep.dir=/shared/project/sweeps/kLP learner.kLP=0.2,0.5,1.0
# - hydra.sweep.dir must be on a filesystem that the login node (the driver) and every compute node see (NFS,
#   Lustre, GPFS; never a node-local /tmp): each job writes its resumable run dir there, and the driver reads the
#   run dirs to skip finished jobs and to write sweep.json. File locks (flock) must work on it.
# - A re-run of the same command, or `python -m ilcframe resume=<sweep_dir>`, submits only the jobs that are not
#   finished; a job killed by its time limit resumes from its ledger. Run the driver inside tmux/screen, or
#   re-run it after a disconnect: the sweep dir, not the driver, holds the state.
# - timeout_min is SLURM's --time per job: size it to one job's campaign with margin (a job past it is killed and
#   resumes on the next re-run, losing at most the trial in flight).
# - array_parallelism is the most jobs of the array running at once (SLURM's %N); partition, and your cluster's
#   account/qos through additional_parameters, e.g. hydra.launcher.additional_parameters={account:lab}.
defaults:
  - submitit_slurm

timeout_min: 120              # per job, minutes (SLURM --time)
cpus_per_task: 1
tasks_per_node: 1
mem_gb: 4
nodes: 1
partition: null               # your partition (SLURM -p); null = the cluster's default
array_parallelism: 64         # at most this many jobs at once
name: ilcframe_${experiment_name}
