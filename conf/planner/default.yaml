# The contact-state planner (SPEC §1 "Planner"; docs/planner.md). Angles in degrees where the key says so.
defaults:
  - /schema/wholearm@_here_: planner
  - _self_
name: default
