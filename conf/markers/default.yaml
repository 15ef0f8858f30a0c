# Three circular markers on the object's face (SPEC §1), object frame (m). The triangle is scalene (sides 35,
# 52, 58 mm) so every wrong marker assignment misfits by >= 13 mm: the orientation is unambiguous over the full
# circle. Every marker lies >= 18 mm inside both the asymmetric and the regular hexagon of SPEC §1.
defaults:
  - /schema/vision@_here_: markers
  - _self_
