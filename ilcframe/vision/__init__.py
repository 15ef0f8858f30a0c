"""ilcframe.vision."""
