# Tendon-driven index finger (SPEC §3), parameters from shared/data/index_finger.md.
# Sources: Theodorou, Todorov & Valero-Cuevas, ACC 2011 (Table I, eqs. 18-29); Valero-Cuevas, Zajac & Burgar 1998.
# Values marked "assumed" are given by neither source. Schema: ilcframe.tendon.params.FingerParams.
# Tendon order: FDP, FDS, EC, EI, RI, UI, LU. Joint order: MCP, PIP, DIP.
defaults:
  - /schema/tendon@_here_: tendon_finger
  - _self_
