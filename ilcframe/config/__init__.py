"""ilcframe.config."""
