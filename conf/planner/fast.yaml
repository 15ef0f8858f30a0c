# Reduced budgets for tests and quick looks (same algorithm as default.yaml).
defaults:
  - default
  - _self_
name: fast
search:
  max_subgoals: 120
  max_expansions: 600
  max_time_s: 10.0
