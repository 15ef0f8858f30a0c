"""The push-learning figure of a whole-arm run (the paper's Figs. 9-12 analogue; docs/wholearm_roll.md).

Three panels over the trials k of a run directory: the RMS object position error (mm) and orientation error
(deg), and the torque finger's constants of the first constant-torque window holding a dynamic push: the push
itself and its quasi-static lead (N m), read from each trial's logged ``feedforward_torque``, ``mode`` and
``constant_torque`` signals (so runs made before the ``push_torque_Nm`` metric existed work too).

    python -m ilcframe.wholearm.campaign.push_figure RUN_DIR [OUT.png]      (default RUN_DIR/push_learning.png)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ilcframe.wholearm.campaign.record import push_constants


def push_series(run_dir: str | Path) -> dict[str, np.ndarray]:
    """Per successful trial: k, position error (m), orientation error (rad), push and lead torque (N m, NaN where
    the plan has none)."""
    from ilcframe.recording import load_run

    run = load_run(run_dir)
    rows = []
    for k in run.trials_ok():
        rec = run.trial(k)
        tau = np.asarray(rec.signals["feedforward_torque"], dtype=float).reshape(-1)
        mode = np.asarray(rec.signals["mode"], dtype=float).reshape(-1).astype(int)
        const = np.asarray(rec.signals["constant_torque"], dtype=float).reshape(-1) > 0.5
        c = push_constants(mode, const, tau)
        m = run.ledger[k]["metrics"]
        rows.append(
            (
                k,
                m["rms_object_position_error_m"],
                m["rms_object_orientation_error_rad"],
                c.get("push_torque_Nm", np.nan),
                c.get("push_lead_torque_Nm", np.nan),
            )
        )
    a = np.array(rows, dtype=float).reshape(-1, 5)
    return dict(k=a[:, 0], position_m=a[:, 1], orientation_rad=a[:, 2], push_Nm=a[:, 3], lead_Nm=a[:, 4])


def push_learning_figure(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Write the figure (module docstring); returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = push_series(run_dir)
    out = Path(out) if out is not None else Path(run_dir) / "push_learning.png"
    fig, ax = plt.subplots(3, 1, figsize=(6.0, 6.4), sharex=True)
    ax[0].plot(s["k"], 1e3 * s["position_m"], "o-", ms=4)
    ax[0].set_ylabel("RMS position error (mm)")
    ax[1].plot(s["k"], np.rad2deg(s["orientation_rad"]), "o-", ms=4, color="C1")
    ax[1].set_ylabel("RMS orientation error (deg)")
    ax[2].plot(s["k"], s["push_Nm"], "o-", ms=4, color="C3", label="dynamic push constant")
    if np.isfinite(s["lead_Nm"]).any():
        ax[2].plot(s["k"], s["lead_Nm"], "s--", ms=4, color="C2", label="quasi-static lead constant")
    ax[2].set_ylabel("torque finger (N m)")
    ax[2].legend(fontsize=8)
    ax[2].set_xlabel("trial k")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle(f"{Path(run_dir).name}: errors and the push constant per trial", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(push_learning_figure(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None))
