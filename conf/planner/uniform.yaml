# The planner as it was before the cell selection and the eager caging release (docs/planner.md "Search
# strategies"): a uniform expansion draws any subgoal alike, and caging releases come only from the random
# simulated transitions. The shipped whole-arm campaigns keep it: their documented results (docs/wholearm_ilc.md,
# docs/wholearm_roll.md) were measured on the plans it makes. default.yaml plans the roll far more often
# (19 of 20 seeds against 2) but makes other plans for the same seeds.
defaults:
  - default
  - _self_
name: uniform
search:
  selection: subgoal
  eager_caging: false
