"""ilcframe.tendon."""
