"""ilcframe.models.wholearm."""
