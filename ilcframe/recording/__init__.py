"""ilcframe.recording."""
