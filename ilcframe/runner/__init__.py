"""ilcframe.runner."""
