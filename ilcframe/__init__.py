"""ilcframe: repeated-trial learning experiments on robotic fingers."""

__version__ = "0.1.0"
