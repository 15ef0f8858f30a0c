"""ilcframe.viz: figures of rig states and results (matplotlib, Agg)."""
