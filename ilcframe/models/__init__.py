"""ilcframe.models."""
