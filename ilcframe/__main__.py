"""``python -m ilcframe``: see :mod:`ilcframe.cli`."""

import sys

from ilcframe.cli import main

if __name__ == "__main__":
    sys.exit(main())
