"""``python -m ilcframe.plan task=<name> [overrides]``: the whole-arm planner's command line.

The command lives with its area (:mod:`ilcframe.wholearm.plan_cli`); this module keeps the short entry point.
"""

from ilcframe.wholearm.plan_cli import main

if __name__ == "__main__":
    main()
