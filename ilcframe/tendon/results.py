"""Results of the tendon-finger taps (SPEC §3): the paper's Table I and Fig. 2 with measured numbers.

Inputs are the trials' :class:`~ilcframe.signals.TrialRecord` (from ``Run.trial(k)``) or the per-trial metrics table
(``Run.metrics``), grouped by controller. Per controller:

- mean ± std of the joint trajectories over the trials (Fig. 2),
- per joint: mean terminal error theta_j(T) - theta_Tj, its variance, mean |error|; success rate (all joints within
  the tolerance); mean control effort; wall time beside the paper's (MATLAB / TensorFlow, one CPU core);
- ``settling_time_s``: the first time after which the mean trajectory stays within the tolerance on every joint;
- the paper's three claims checked on these numbers (:func:`paper_claims`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from ilcframe.signals import TrialRecord
from ilcframe.tendon.params import JOINTS

#: run times reported in the paper (Section IV), s
PAPER_WALL_S = {"ilqg": 6261.536317, "mppi": 7923.996634, "fbsde": 8040.74667883}
#: the wall-time targets for 128 trials on 2 cores (FBSDE: its 10,000 training iterations), s
TARGET_WALL_S = {"ilqg": 60.0, "mppi": 120.0, "fbsde": 600.0}
#: the paper's Table I, verbatim
PAPER_TABLE = {
    "ilqg": ("Requires low computational resources", "Requires differentiability conditions", "Adequate"),
    "mppi": ("Applicability to non-differentiable models", "Requires a GPU to run in real time", "Best"),
    "fbsde": ("Consistently reaches target", "Computationally intensive", "Good"),
}
JOINT_KEYS = [j.lower() for j in JOINTS]


def joint_trajectories(records: Sequence[TrialRecord]) -> tuple[np.ndarray, np.ndarray]:
    """(t (N+1,), theta (n_trials, N+1, 3)) of the successful trials; they must share one time grid."""
    ok = [r for r in records if r.status == "ok"]
    if not ok:
        raise ValueError("no successful trials to summarise")
    t = ok[0].t
    if any(r.t.shape != t.shape or not np.allclose(r.t, t) for r in ok):
        raise ValueError("the trials do not share one time grid (mixed controllers or durations?)")
    return t, np.stack([r.signals["theta"] for r in ok])


def trajectory_stats(records: Sequence[TrialRecord]) -> dict[str, np.ndarray]:
    """{"t": (N+1,), "mean": (N+1, 3), "std": (N+1, 3)} of the joint angles over the trials (ddof = 1)."""
    t, th = joint_trajectories(records)
    return {"t": t, "mean": th.mean(0), "std": th.std(0, ddof=1) if th.shape[0] > 1 else np.zeros_like(th[0])}


def settling_time(records: Sequence[TrialRecord], target: np.ndarray, tol: float) -> float:
    """First t after which |mean theta_j(t) - theta_Tj| < tol for every joint until the end (inf if never)."""
    s = trajectory_stats(records)
    inside = np.all(np.abs(s["mean"] - target) < tol, axis=1)
    if not inside[-1]:
        return float("inf")
    outside = np.flatnonzero(~inside)
    return float(s["t"][outside[-1] + 1] if outside.size else s["t"][0])


def terminal_summary(metrics: pd.DataFrame, tol: float = 0.1) -> dict[str, float]:
    """Per-joint terminal statistics from a per-trial metrics table (columns as in ``tendon_common.METRICS``)."""
    m = metrics[metrics["status"] == "ok"] if "status" in metrics else metrics
    out: dict[str, float] = {"n_trials": float(len(m))}
    errs = np.stack([m[f"terminal_error_{j}_rad"].to_numpy(float) for j in JOINT_KEYS], 1)
    for i, j in enumerate(JOINT_KEYS):
        out[f"{j}_mean_error_rad"] = float(errs[:, i].mean())
        out[f"{j}_std_rad"] = float(errs[:, i].std(ddof=1)) if len(m) > 1 else 0.0
        out[f"{j}_variance_rad2"] = out[f"{j}_std_rad"] ** 2
        out[f"{j}_mean_abs_error_rad"] = float(np.abs(errs[:, i]).mean())
    out["success_rate"] = float(np.mean(np.all(np.abs(errs) < tol, axis=1)))
    out["terminal_error_rad_mean"] = float(m["terminal_error_rad"].mean())
    out["rms_joint_error_rad_mean"] = float(m["rms_joint_error_rad"].mean())
    out["control_effort_mean"] = float(m["control_effort"].mean())
    out["all_joints_mean_below_tol"] = float(all(abs(out[f"{j}_mean_error_rad"]) < tol for j in JOINT_KEYS))
    return out


def metrics_frame(records: Sequence[TrialRecord]) -> pd.DataFrame:
    """The per-trial metrics of in-memory records, shaped like ``Run.metrics``."""
    return pd.DataFrame([{"status": r.status, **r.metrics} for r in records])


def results_table(
    groups: Mapping[str, pd.DataFrame], wall_s: Mapping[str, float] | None = None, tol: float = 0.1
) -> pd.DataFrame:
    """Table I with measured numbers: one row per controller (key = "ilqg", "mppi", "fbsde" or a variant name)."""
    rows = []
    for name, metrics in groups.items():
        base = name.split("_")[0]
        row = {"controller": name, **terminal_summary(metrics, tol)}
        if wall_s and name in wall_s:
            row["wall_s"] = float(wall_s[name])
            if base in PAPER_WALL_S:
                row["paper_wall_s"] = PAPER_WALL_S[base]
                row["speedup_vs_paper"] = PAPER_WALL_S[base] / max(row["wall_s"], 1e-9)
        if base in PAPER_TABLE:
            row["paper_advantage"], row["paper_limitation"], row["paper_performance"] = PAPER_TABLE[base]
        rows.append(row)
    return pd.DataFrame(rows).set_index("controller")


#: the comparisons a claim can make of its controller's number (``value``) with the best of the others'
CLAIM_RELATIONS = {"<": lambda value, threshold: value < threshold, ">": lambda value, threshold: value > threshold}


def claim_row(claim: str, subject: str, numbers: Mapping[str, float], relation: str, unit: str) -> dict:
    """One checked claim: ``subject``'s number ``value`` against ``threshold``, the lowest (relation ``<``) or the
    highest (``>``) of the other controllers' numbers. ``holds`` is that strict comparison: a tie, or a NaN on
    either side, does not hold."""
    value = float(numbers[subject])
    others = [float(v) for n, v in numbers.items() if n != subject]
    threshold = (min if relation == "<" else max)(others) if others else float("nan")
    return {
        "claim": claim,
        "holds": bool(CLAIM_RELATIONS[relation](value, threshold)),
        "subject": subject,
        "value": value,
        "relation": relation,
        "threshold": threshold,
        "unit": unit,
        "measured": "; ".join(f"{n}: {float(v):.3g} {unit}" for n, v in numbers.items()),
    }


def paper_claims(table: pd.DataFrame, settling: Mapping[str, float] | None = None) -> pd.DataFrame:
    """The paper's claims (SPEC §3 "Reported results") checked on :func:`results_table` rows ilqg, mppi, fbsde.

    One row per claim (:func:`claim_row`): ``claim``, ``holds``, the claim's ``subject`` controller, its ``value``,
    the ``relation`` it must have to ``threshold`` (the best of the other two), ``unit``, and every controller's
    number (``measured``). Claims need all three controllers; the settling-time claim also needs ``settling``
    (:func:`settling_time`) for all three. No rows (and no columns) when a controller is missing."""
    need = [n for n in ("ilqg", "mppi", "fbsde") if n in table.index]
    rows = []
    if len(need) == 3:
        var = table.loc[need, [f"{j}_variance_rad2" for j in JOINT_KEYS]].sum(axis=1)
        rows.append(claim_row("FBSDE has the lowest terminal variance", "fbsde", var.to_dict(), "<", "rad^2"))
        dip = table.loc[need, "dip_mean_abs_error_rad"]
        rows.append(claim_row("iLQG is worst on the DIP joint", "ilqg", dip.to_dict(), ">", "rad"))
        if settling and all(n in settling for n in need):
            st = {n: float(settling[n]) for n in need}
            rows.append(claim_row("MPPI converges fastest", "mppi", st, "<", "s (settling time)"))
        rms = table.loc[need, "rms_joint_error_rad_mean"]
        rows.append(claim_row("MPPI converges fastest (lowest RMS distance to the target)", "mppi", rms.to_dict(),
                              "<", "rad"))
    return pd.DataFrame(rows)


def plot_trajectories(stats: Mapping[str, dict[str, np.ndarray]], target: np.ndarray, axes=None):
    """Fig. 2: mean ± std of each joint angle per controller; returns the matplotlib Figure."""
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), constrained_layout=True)
    else:
        fig = axes[0].figure
    for name, s in stats.items():
        for j, ax in enumerate(axes):
            (line,) = ax.plot(s["t"], np.degrees(s["mean"][:, j]), label=name)
            lo, hi = s["mean"][:, j] - s["std"][:, j], s["mean"][:, j] + s["std"][:, j]
            ax.fill_between(s["t"], np.degrees(lo), np.degrees(hi), color=line.get_color(), alpha=0.25)
    for j, ax in enumerate(axes):
        ax.axhline(np.degrees(target[j]), color="k", ls="--", lw=0.8)
        ax.set_title(f"{JOINTS[j]}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("angle [deg]")
    axes[0].legend()
    return fig
