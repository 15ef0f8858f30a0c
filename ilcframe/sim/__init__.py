"""ilcframe.sim."""
