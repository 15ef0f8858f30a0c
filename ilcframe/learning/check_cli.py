"""The text, JSON and figure of ``python -m ilcframe.learning check``, and its command line.

:mod:`ilcframe.learning.check` computes the result (:class:`~ilcframe.learning.check.CheckResult`); this module
prints it (``format_report``, ``result_json``), draws it (``plot_check``: c(w) over frequency in Hz with the
line at 1, and the lifted eigenvalues with the unit circle and the ||M||_2 circle) and runs the command
(``add_arguments``, ``run``, ``report_errors``; exit status 0 checked, 2 bad input).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ilcframe.errors import ConfigError, IlcError
from ilcframe.learning.check import CheckResult, check_config
from ilcframe.learning.frequency import plot_convergence_curve

__all__ = ["add_arguments", "format_report", "plot_check", "report_errors", "result_json", "run"]


def format_report(r: CheckResult) -> str:
    """The check as text: law, N, max c(w) and where, margin, rho and ||M||_2, the verdict."""
    lines = [
        f"learning check: experiment {r.experiment}, learner {r.law}",
        f"  trial: N = {r.n_samples} samples at dt = {r.dt:g} s ({1 / r.dt:g} Hz), m = {r.n_inputs} input(s), "
        f"p = {r.n_outputs} output(s), relative degree {r.shift}; linear (defect {r.linearity_defect:.1e})",
        f"  frequency domain  c(w) = sigma_max(Q (I - L G)): max {r.max_c:.4g} at {r.peak_hz:.3g} Hz, "
        f"margin {r.margin:+.4g} ({'monotone' if r.margin > 0 else 'amplified band'}; {r.curve.size} frequencies "
        f"to {r.freq_hz[-1]:g} Hz)",
    ]
    L = r.lifted
    if L is None:
        lines.append("  lifted: skipped (--no-lifted)")
    else:
        err = "n/a" if L.error_norm_2 is None else f"{L.error_norm_2:.4g}"
        frame = "u(0..N-1-s)" if L.frame == "reachable" else "u(0..N-1)"
        lines += [
            f"  lifted  M = Q (I - L G) on {frame}, {L.size} x {L.size}: spectral radius {L.spectral_radius:.6g} "
            f"({'< 1 converges' if L.spectral_radius < 1 else '>= 1 diverges'}; eigenvalues {L.eig_method})",
            f"          2-norm {L.norm_2:.6g} ({'< 1 monotone' if L.norm_2 < 1 else '>= 1 not monotone'}); "
            f"||Q||_2 {L.q_norm_2:.4g}; error domain ||G M G^-1||_2 {err}",
        ]
    lines.append(f"  verdict: {r.verdict_text}")
    lines += [f"  note: {n}" for n in r.notes]
    lines.append("  time: " + ", ".join(f"{k} {v:.2f} s" for k, v in r.timings_s.items()))
    return "\n".join(lines)


def result_json(r: CheckResult, figure: str | None = None) -> dict[str, Any]:
    """One JSON object of the check's numbers (the curve left out)."""
    L = r.lifted
    return {
        "experiment": r.experiment, "law": r.law, "n_samples": r.n_samples, "n_inputs": r.n_inputs,
        "n_outputs": r.n_outputs, "dt": r.dt, "shift": r.shift,
        "max_c": r.max_c, "peak_hz": r.peak_hz, "margin": r.margin, "frequency_points": int(r.curve.size),
        "lifted": None if L is None else {
            "frame": L.frame, "size": L.size, "spectral_radius": L.spectral_radius, "norm_2": L.norm_2,
            "q_norm_2": L.q_norm_2, "error_norm_2": L.error_norm_2, "eig_method": L.eig_method,
            "tail_coupling": L.tail_coupling},
        "verdict": r.verdict, "verdict_text": r.verdict_text, "linearity_defect": r.linearity_defect,
        "notes": list(r.notes), "timings_s": dict(r.timings_s), "figure": figure,
    }


def plot_check(r: CheckResult):
    """A Figure: c over frequency in Hz with the line at 1 (log scale beyond 10); beside it M's eigenvalues, the unit
    circle and the circle of radius ||M||_2."""
    fig = plot_convergence_curve(2 * np.pi * r.freq_hz * r.dt, r.curve, fs_hz=1 / r.dt)
    ax = fig.axes[0]
    ax.plot([r.peak_hz], [r.max_c], "o", color="C3", label=f"max {r.max_c:.3g} at {r.peak_hz:.3g} Hz")
    ax.set_title(f"{r.experiment} / {r.law}: margin {r.margin:+.3g}")
    if r.max_c > 10:
        ax.set_yscale("log")
    ax.legend(fontsize=8)
    if r.lifted is None:
        return fig
    L = r.lifted
    fig.set_size_inches(11, 4.2)
    grid = fig.add_gridspec(1, 2, width_ratios=[1.5, 1])
    ax.set_subplotspec(grid[0])
    ax2 = fig.add_subplot(grid[1])
    phi = np.linspace(0, 2 * np.pi, 361)
    ax2.plot(np.cos(phi), np.sin(phi), "k--", linewidth=1, label="|z| = 1")
    ax2.plot(L.norm_2 * np.cos(phi), L.norm_2 * np.sin(phi), ":", color="C1", label=f"||M||_2 = {L.norm_2:.4g}")
    ax2.plot(L.eigenvalues.real, L.eigenvalues.imag, "x", color="C0", markersize=4,
             label=f"eig(M), rho = {L.spectral_radius:.4g}")
    rho = max(1.0, L.spectral_radius)
    view = 1.15 * max(rho, min(L.norm_2, 2 * rho))  # a huge ||M||_2 would hide the eigenvalues: its circle is clipped
    ax2.set_xlim(-view, view)
    ax2.set_ylim(-view, view)
    ax2.set_aspect("equal")
    ax2.set_xlabel("Re")
    ax2.set_ylabel("Im")
    ax2.set_title(f"lifted M ({L.size} x {L.size}): {r.verdict.replace('_', ' ')}", fontsize=10)
    ax2.legend(fontsize=8, loc="lower left")
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------------------- CLI


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("overrides", nargs="*", help="config overrides, e.g. experiment=finger learner.kLP=0.5")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the report")
    p.add_argument("--out", type=Path, help="the figure's path (default: ./learning_check_<experiment>_<law>.png)")
    p.add_argument("--no-lifted", action="store_true",
                   help="skip the lifted probes and matrix analysis (N (m + p) updates, dense linear algebra): "
                        "frequency-domain check only")


def run(args: argparse.Namespace) -> int:
    """The ``check`` subcommand: compose, build, check, print, draw. IlcError for bad input."""
    from ilcframe.config.store import compose_config, register_schemas

    register_schemas()
    cfg = compose_config("config", list(args.overrides))
    result = check_config(cfg, lifted=not args.no_lifted, announce=lambda msg: print(msg, file=sys.stderr))
    out = args.out or Path.cwd() / f"learning_check_{result.experiment}_{result.law}.png"
    fig = plot_check(result)
    try:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=110)
    except OSError as e:
        raise ConfigError("--out", f"cannot write the figure to {out}: {e}") from None
    path = str(Path(out).resolve())
    if args.json:
        print(json.dumps(result_json(result, path)))
    else:
        print(format_report(result))
        print(f"  figure: {path}")
    return 0


def report_errors(fn, args: argparse.Namespace) -> int:
    """``fn(args)``, an IlcError printed as one line on stderr with exit status 2 (ILCFRAME_DEBUG=1: raised)."""
    try:
        return fn(args)
    except IlcError as e:
        if os.environ.get("ILCFRAME_DEBUG"):
            raise
        print(f"error: {e}", file=sys.stderr)
        return 2
