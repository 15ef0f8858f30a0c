"""ilcframe.planning."""
