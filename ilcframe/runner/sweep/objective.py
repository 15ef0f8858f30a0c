"""The objective a tuning study minimises, read from a finished run dir (never from the task's return value).

    objective:
      metric: null      # a metric of the run's ledger; null = the experiment's primary metric
      reduce: last      # last | min | mean | auc
      diverged: null    # the value given to a run that diverged (e.g. 1.0e3); null = the study trial fails

over the run's committed trials k = 1..N with status ok, y_k the metric:
``last`` = y_N, ``min`` = min_k y_k, ``mean`` = (1/N) sum_k y_k, ``auc`` = the area under the convergence curve,
the trapezoidal integral of y over k (sum_k y_k - (y_1 + y_N)/2; a run that converges faster scores lower).
A run that is not done/converged, or has no ok trial, has no objective (None): the study trial fails, unless it
diverged and ``diverged`` gives it a value.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.integrate import trapezoid

from ilcframe.config.sections import check, typed_section
from ilcframe.errors import RunDirError
from ilcframe.recording.run import load_run
from ilcframe.rundir import read_run_json
from ilcframe.runner.sweep.load import SUCCEEDED

log = logging.getLogger(__name__)

REDUCTIONS = ("last", "min", "mean", "auc")


@dataclass(frozen=True)
class Objective:
    metric: str | None = None
    reduce: str = "last"
    diverged: float | None = None

    def __post_init__(self) -> None:
        check(self.reduce in REDUCTIONS, "reduce", f"unknown reduction {self.reduce!r}", ", ".join(REDUCTIONS))
        check(self.diverged is None or math.isfinite(self.diverged), "diverged", "must be a finite number or null")

    @classmethod
    def from_config(cls, section: Any) -> Objective:
        return typed_section(section, cls, "hydra.sweeper.objective")

    def of_values(self, y: np.ndarray, k: np.ndarray) -> float:
        """The reduction of metric values y (N,) at trials k (N,)."""
        if self.reduce == "last":
            return float(y[-1])
        if self.reduce == "min":
            return float(np.min(y))
        if self.reduce == "mean":
            return float(np.mean(y))
        return float(trapezoid(y, k)) if y.size > 1 else float(y[0])

    def of_run(self, run_dir: str | Path) -> float | None:
        """The objective of the run in ``run_dir``, or None if it has none (see the module docstring)."""
        try:
            status = read_run_json(Path(run_dir)).get("status")
            if status == "diverged":  # possibly at trial 1, with no trial committed (no ledger)
                return self.diverged
            if status not in SUCCEEDED:
                return None
            run = load_run(run_dir, verify_digests=False)
        except RunDirError as e:  # damaged: no objective (the study trial fails, with this reason logged)
            log.warning("no objective from %s: %s", run_dir, e)
            return None
        metric = self.metric or run.info.get("primary_metric")
        frame = run.metrics[run.metrics["status"] == "ok"]
        if metric is None or metric not in frame or frame.empty:
            return None
        y = frame[metric].to_numpy(float)
        value = self.of_values(y, frame.index.to_numpy(float))
        return value if math.isfinite(value) else None
