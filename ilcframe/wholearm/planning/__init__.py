"""ilcframe.wholearm.planning."""
