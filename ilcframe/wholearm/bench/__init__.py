"""ilcframe.wholearm.bench."""
