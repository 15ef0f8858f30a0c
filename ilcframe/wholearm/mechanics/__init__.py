"""ilcframe.wholearm.mechanics."""
