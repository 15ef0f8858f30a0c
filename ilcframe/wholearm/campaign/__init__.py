"""ilcframe.wholearm.campaign."""
