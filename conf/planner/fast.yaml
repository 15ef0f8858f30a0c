# Reduced budgets for tests and quick looks (same algorithm as default.yaml).
defaults:
  - default
  - _self_
name: fast
search:
  max_subgoals: 120
  max_expansions: 600
  max_time_s: 60.0        # a wall-clock cap; max_expansions bounds the work (a loaded 2-core machine needs more than 10 s)
