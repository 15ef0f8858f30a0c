"""``python -m ilcframe.bench NAME [args]``: run benchmark NAME and print JSON lines.

The core's benchmarks are the modules of this package (``core``, ``vision``, ...); an area's (and another
package's) are offered through the ``ilcframe.benchmarks`` entry-point group
(``rig = "ilcframe.wholearm.bench.rig:main"``).
Each is a ``main(argv: list[str]) -> None`` that prints one JSON object per line. Only the one asked for is imported.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
from collections.abc import Callable
from importlib.metadata import entry_points

import ilcframe.bench as pkg

ENTRY_POINT_GROUP = "ilcframe.benchmarks"


def _targets() -> dict[str, str]:
    """name -> "module:main" for every benchmark on offer."""
    found = {m.name: f"ilcframe.bench.{m.name}:main" for m in pkgutil.iter_modules(pkg.__path__)
             if not m.name.startswith("_")}
    found.update({ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)})
    return found


def available() -> list[str]:
    return sorted(_targets())


def load(name: str) -> Callable[[list[str]], None]:
    module, _, attr = _targets()[name].partition(":")
    return getattr(importlib.import_module(module), attr or "main")


def main(argv: list[str] | None = None) -> int:
    from ilcframe.config.store import take_searchpath_args

    # hydra.searchpath=[file:///abs/dir] anywhere on the line: the user's configs for the benchmark's compositions
    argv = take_searchpath_args(sys.argv[1:] if argv is None else argv)
    names = available()
    if not argv or argv[0] in ("-h", "--help"):
        print(f"usage: python -m ilcframe.bench NAME [args]   (NAME one of: {', '.join(names)})")
        return 0 if argv else 2
    name = argv[0]
    if name not in names:
        print(f"error: unknown benchmark {name!r}; available: {', '.join(names)}", file=sys.stderr)
        return 2
    load(name)(argv[1:])
    return 0


if __name__ == "__main__":
    sys.exit(main())
