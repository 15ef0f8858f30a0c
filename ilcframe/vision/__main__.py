"""``python -m ilcframe.vision calibrate|estimate ...``: see :mod:`ilcframe.vision.cli`."""

from __future__ import annotations

import sys

from ilcframe.vision.cli import main

if __name__ == "__main__":
    sys.exit(main())
