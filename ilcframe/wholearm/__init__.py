"""ilcframe.wholearm."""
