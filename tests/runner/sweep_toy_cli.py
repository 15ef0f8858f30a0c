"""The CLI with the ``sweep_toy`` experiment registered: in-process for tests (:func:`toy_cli`), or as a script
(``python tests/runner/sweep_toy_cli.py ARGS``) for tests that must kill it. Basic launcher only (a launcher's
worker processes would not have the experiment registered)."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import sweep_toy  # noqa: E402,F401  (registers the experiment)

SEARCH = f"hydra.searchpath=[file://{HERE / 'sweep_conf'}]"


@dataclass
class Result:
    code: int
    out: str
    err: str


def toy_cli(capsys, args: list[str]) -> Result:
    """``python -m ilcframe ARGS`` in this process; its exit code and captured stdout / stderr."""
    from hydra.core.global_hydra import GlobalHydra

    from ilcframe import cli

    GlobalHydra.instance().clear()
    capsys.readouterr()
    try:
        code = cli.main(list(args))
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 1
    finally:
        GlobalHydra.instance().clear()
        cli._TASK_STARTED = False
    captured = capsys.readouterr()
    return Result(code, captured.out, captured.err)


if __name__ == "__main__":
    from ilcframe.cli import main

    sys.exit(main(sys.argv[1:]))
