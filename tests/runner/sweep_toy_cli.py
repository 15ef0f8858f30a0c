"""``python -m ilcframe`` with the ``sweep_toy`` experiment registered (tests' subprocesses; basic launcher only)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import sweep_toy  # noqa: E402,F401  (registers the experiment)

from ilcframe.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
