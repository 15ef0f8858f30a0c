"""``python -m ilcframe.bench NAME [args]``: run benchmark ``ilcframe/bench/NAME.py`` and print JSON lines.

Each benchmark module defines ``main(argv: list[str]) -> None`` that prints one JSON object per line.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import ilcframe.bench as pkg


def available() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_"))


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    names = available()
    if not argv or argv[0] in ("-h", "--help"):
        print(f"usage: python -m ilcframe.bench NAME [args]   (NAME one of: {', '.join(names)})")
        return 0 if argv else 2
    name = argv[0]
    if name not in names:
        print(f"error: unknown benchmark {name!r}; available: {', '.join(names)}", file=sys.stderr)
        return 2
    importlib.import_module(f"ilcframe.bench.{name}").main(argv[1:])
    return 0


if __name__ == "__main__":
    sys.exit(main())
