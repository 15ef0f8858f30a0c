"""ilcframe.bench."""
