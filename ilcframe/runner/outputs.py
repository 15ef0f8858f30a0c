"""Human- and script-facing outputs of a run: summary.json and convergence.png, rebuilt from the ledger."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from ilcframe.rundir import CONVERGENCE_PNG, SUMMARY_JSON, write_bytes_atomic, write_json_atomic


def write_summary(run_dir: Path, experiment: str, status: str, metrics: dict[str, str],
                  entries: list[dict[str, Any]]) -> None:
    trials = [{"k": e["k"], "status": e["status"], **e["metrics"]} for e in entries]
    write_json_atomic(run_dir / SUMMARY_JSON, {
        "experiment": experiment,
        "status": status,
        "n_trials": len(entries),
        "metrics": metrics,
        "trials": trials,
    })


def write_convergence_png(run_dir: Path, experiment: str, metrics: dict[str, str], primary: str,
                          entries: list[dict[str, Any]]) -> None:
    """One panel per numeric metric (the primary first), log scale when all values are positive."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [primary] + [m for m in metrics if m != primary]
    names = [n for n in names if any(isinstance(e["metrics"].get(n), (int, float)) for e in entries)][:4]
    if not names:
        return
    fig, axes = plt.subplots(len(names), 1, figsize=(6.4, 2.2 + 1.6 * len(names)), sharex=True, squeeze=False)
    ks = np.array([e["k"] for e in entries])
    failed = np.array([e["status"] != "ok" for e in entries])
    for ax, name in zip(axes[:, 0], names, strict=False):
        y = np.array([e["metrics"].get(name, np.nan) for e in entries], dtype=float)
        ax.plot(ks, y, "o-", color="C0", ms=4)
        if failed.any():
            ax.plot(ks[failed], y[failed], "x", color="C3", ms=8, label="failed trial")
            ax.legend(loc="best", fontsize=8)
        finite = y[np.isfinite(y)]
        if finite.size and np.all(finite > 0) and finite.max() > 10 * finite.min():
            ax.set_yscale("log")
        ax.set_ylabel(name, fontsize=8)
        ax.set_title(metrics.get(name, name), fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    axes[-1, 0].set_xlabel("trial k")
    axes[-1, 0].xaxis.get_major_locator().set_params(integer=True)
    fig.suptitle(f"{experiment}: error per trial", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_bytes_atomic(run_dir / CONVERGENCE_PNG, buf.getvalue())
