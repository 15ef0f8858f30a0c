# @package _global_
# The sweep tests' cheap experiment (tests/runner/sweep_toy.py).
experiment_name: sweep_toy
campaign:
  n_trials: 2
  progress: false
learner:
  gain: 0.5
