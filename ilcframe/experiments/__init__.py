"""ilcframe.experiments."""
