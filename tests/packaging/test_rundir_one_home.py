"""The run directory has one home: no module outside ``ilcframe/rundir/`` spells a run dir's file names.

Every reader and writer goes through :mod:`ilcframe.rundir` (its names, ledger reader, atomic write, memory store);
import-linter keeps the package below ``recording`` and ``runner``. This test keeps the other half: a module that
wrote ``run_dir / "ledger.jsonl"`` would have its own idea of the layout. Docstrings and comments may name files.
"""

from __future__ import annotations

import ast
from pathlib import Path

import ilcframe
from ilcframe import rundir

PACKAGE = Path(ilcframe.__file__).parent
NAMES = {rundir.RUN_JSON, rundir.RUN_CONFIG, rundir.LEDGER, rundir.SUMMARY_JSON, rundir.CONVERGENCE_PNG,
         rundir.SWEEP_MANIFEST, rundir.UNCOMMITTED_DIR, rundir.HYDRA_CONFIG, rundir.HYDRA_OVERRIDES}


def _docstrings(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                ids.add(id(first.value))
    return ids


def spelled_names(source: str) -> list[tuple[int, str]]:
    """(line, literal) for each string constant that is, or ends in ``/`` and, a run dir file name."""
    tree = ast.parse(source)
    skip = _docstrings(tree)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in skip:
            text = node.value.strip()
            if text in NAMES or any(text.endswith("/" + n) for n in NAMES):
                out.append((node.lineno, node.value))
    return out


def test_the_checker_finds_a_spelled_name():
    assert spelled_names('p = run_dir / "ledger.jsonl"\n') == [(1, "ledger.jsonl")]
    assert spelled_names('"""Reads run.json."""\nx = 1\n') == []


def test_no_module_outside_rundir_spells_a_run_dir_file_name():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.is_relative_to(PACKAGE / "rundir"):
            continue
        found += [f"{path.relative_to(PACKAGE)}:{line}: {text!r}" for line, text in spelled_names(path.read_text())]
    assert not found, "use the names in ilcframe.rundir instead:\n" + "\n".join(found)
