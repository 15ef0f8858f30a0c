"""ilcframe.wholearm.sim."""
