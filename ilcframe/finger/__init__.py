"""ilcframe.finger."""
