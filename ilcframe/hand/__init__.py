"""ilcframe.hand."""
