"""ilcframe.control."""
