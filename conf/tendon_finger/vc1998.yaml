# Alternative constant moment arms: Valero-Cuevas, Zajac & Burgar 1998 at MCP 45, PIP 45, DIP 10 deg (mm),
# from shared/data/index_finger.md ("Alternative" table). Everything else as finger/default.
defaults:
  - default
  - _self_
moment_arms: constant
moment_arms_mm:
  - [12.00, 13.20, -7.77, -7.77, 2.00, 4.00, 7.00]     # MCP
  - [6.50, 5.85, -1.375, -1.375, 0.00, -2.14, -2.14]   # PIP
  - [3.64, 0.00, -0.75, -0.75, 0.00, -0.405, -0.405]   # DIP
