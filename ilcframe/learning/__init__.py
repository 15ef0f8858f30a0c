"""ilcframe.learning."""
