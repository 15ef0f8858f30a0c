"""analysis/hand.ipynb executes headless (reduced GA/ILC settings inside; ~25 s) and shows its tables and figures."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

pytestmark = pytest.mark.slow  # end-to-end: the fast tier (-m 'not slow') skips it

ROOT = Path(__file__).resolve().parents[2]


def test_hand_notebook_executes():
    nb = nbformat.read(ROOT / "analysis" / "hand.ipynb", as_version=4)
    NotebookClient(nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 5  # hand drawing, Figs. 3-4 (thumb), Figs. 5-6 (index), Fig. 7, ILC
    text = "".join(o.get("data", {}).get("text/plain", "") + o.get("text", "") for o in outputs)
    assert "E (paper)" in text and "ratio E(10)/E(1)" in text
