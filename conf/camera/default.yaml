# The emulated camera (ilcframe.vision; SPEC §1: the object pose is measured from three markers by a camera).
# A fixed monochrome 640x480 camera 0.55 m in front of the plate, looking at the workspace (object centre in
# x ∈ [-0.12, 0.12] m, y ∈ [0, 0.2] m, plus the fingers): about 1.3 px per mm on the marker face.
# Units: SI (m, s) unless the key says otherwise (_deg, _px, _dn = 8-bit digital numbers, _level = reflectance 0..1).
defaults:
  - /schema/vision@_here_: camera
  - _self_
