# python -m ilcframe.plan task=<name> [overrides]: plan a task and write plan.json + plan.npz + figures to out_dir.
# Rig and object come from conf/rig/<task.rig>.yaml and conf/object/<task.object>.yaml; change them with
# +rig_overrides.<key>=<value> / +object_overrides.<key>=<value> (the plan records the result and its hash).
defaults:
  - _self_
  - task: asym_hexagon
  - planner: default

out_dir: trials/plans/${task.name}   # git-ignored; a plan for the learning campaign may live anywhere
rig_overrides: {}
object_overrides: {}
figures: true
cache_dir: trials/plans/cache   # also file the plan where campaigns look for it (same settings, same key); null: not

hydra:
  run:
    dir: ${out_dir}
  output_subdir: null
  job:
    chdir: false
