"""``python -m ilcframe.notebook DIR --out OUT.ipynb``: an executed copy of an analysis notebook for a run or a sweep.

    python -m ilcframe.notebook trials/finger/2026-01-01_10-00-00 --out finger.ipynb
    python -m ilcframe.notebook multirun/2026-01-01/10-00-00 --out sweep.ipynb            # a sweep dir
    python -m ilcframe.notebook RUN_DIR --notebook wholearm --out wholearm.ipynb --timeout 300

DIR is a run dir (it holds ``run.json``) or a sweep dir (it holds ``sweep.json``, or job sub-dirs with ``run.json``).
The notebooks ship inside the package as ``ilcframe.analysis`` (the repository's top-level ``analysis/``):

    convergence     (the default) any run or sweep, from what the run itself declares: one panel per metric of
                    summary.json (the primary metric first), every recorded signal of the first, middle and last
                    trial (each channel of a 2-D signal, trailing axes flattened), every signal's RMS per trial, and
                    for a sweep the jobs' table, curves per job and the last value against each swept key. Given
                    only a sweep, the run sections show the job with the lowest last primary metric.
    wholearm        the whole-arm campaign's figures (``wholearm_*`` runs; SPEC section 1)
    hand            the five-finger hand's tables and figures (computed in the notebook; a ``hand_ilc`` run adds
                    its error per trial)
    tendon_finger   the tendon-driven finger's tap comparison and ILC curve (``tendon_*`` runs)

The notebook is told DIR through the environment (``ILCFRAME_RUN`` or ``ILCFRAME_SWEEP``; ``ILCFRAME_TENDON_RUNS``
for tendon_finger) and, in a notebook with a cell tagged ``parameters``, by a cell inserted after it that sets
``RUN_DIR`` and ``SWEEP_DIR``, so the written copy re-runs on the same data. It runs in an IPython kernel of this
interpreter, in the current directory, one cell at a time (a line per cell on stderr), each cell within
``--timeout`` seconds. Executing needs nbclient, nbformat and ipykernel: ``pip install 'ilcframe[analysis]'``.

Exit codes: 0 written; 1 a cell raised, timed out or the kernel died (the error line names the cell and the
exception; the partly executed notebook is still written to OUT, to look at); 2 bad input (a DIR that is neither a
run nor a sweep, an OUT whose directory does not exist, a notebook for another area's runs, a missing extra).

This module also holds the small helpers the notebooks use to read a run as it declares itself
(:func:`declared_metrics`, :func:`primary_metric`, :func:`signal_channels`, the sweep helpers).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import math
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ilcframe.errors import IlcError
from ilcframe.rundir import RUN_JSON, SWEEP_MANIFEST, peek_run_json, write_bytes_atomic

if TYPE_CHECKING:
    from ilcframe.recording.run import Run
    from ilcframe.runner.sweep.load import Sweep
    from ilcframe.signals import TrialRecord

#: --notebook NAME -> the file in ilcframe.analysis
NOTEBOOKS = {
    "convergence": "convergence.ipynb",
    "wholearm": "wholearm.ipynb",
    "hand": "hand.ipynb",
    "tendon_finger": "tendon_finger.ipynb",
}
#: an area's notebook reads runs whose experiment name starts with this (the hand notebook computes its own
#: results; a hand_ilc run only adds its error per trial)
AREA_EXPERIMENTS = {"wholearm": "wholearm", "tendon_finger": "tendon"}
EXTRA = "analysis"  # pip install 'ilcframe[analysis]'
NEEDS = ("nbclient", "nbformat", "ipykernel")
#: the environment variables the notebooks read (cleared for the kernel, then set from DIR)
ENV_VARS = ("ILCFRAME_RUN", "ILCFRAME_SWEEP", "ILCFRAME_TENDON_RUNS", "ILCFRAME_TENDON_DEMO")


class NotebookError(IlcError):
    """A notebook cell raised, timed out, or its kernel died; the partly executed notebook was written."""


# ------------------------------------------------------------------------------------------- where things are
def notebook_dir() -> Path:
    """The directory of the shipped notebooks: ``ilcframe/analysis`` in an installed wheel, the repository's
    ``analysis/`` in a checkout (as :func:`ilcframe.config.store.conf_dir` finds ``conf/``)."""
    package = Path(__file__).resolve().parent
    for path in (package / "analysis", package.parent / "analysis"):
        if (path / NOTEBOOKS["convergence"]).is_file():
            return path
    raise IlcError(f"ilcframe's notebooks are missing (looked in {package / 'analysis'}): reinstall ilcframe")


def notebook_path(name: str) -> Path:
    """The shipped notebook ``name`` (a key of :data:`NOTEBOOKS`)."""
    if name not in NOTEBOOKS:
        raise IlcError(f"unknown notebook {name!r} (choose from {', '.join(NOTEBOOKS)})")
    return notebook_dir() / NOTEBOOKS[name]


def dir_kind(path: str | Path) -> str | None:
    """``"run"`` for a run dir (holds run.json), ``"sweep"`` for a sweep dir (holds sweep.json, or job sub-dirs
    holding run.json), else None."""
    p = Path(path)
    if not p.is_dir():
        return None
    if (p / RUN_JSON).is_file():
        return "run"
    if (p / SWEEP_MANIFEST).is_file() or any(d.is_dir() and (d / RUN_JSON).is_file() for d in p.iterdir()):
        return "sweep"
    return None


def newest_run(trials: str | Path) -> Path | None:
    """The run dir under ``trials/<experiment>/`` whose run.json changed last, or None."""
    found = sorted(Path(trials).glob("*/*/" + RUN_JSON), key=lambda p: p.stat().st_mtime)
    return found[-1].parent if found else None


# ---------------------------------------------------------------------------------- a run as it declares itself
def declared_metrics(run: Run) -> dict[str, str]:
    """Metric name -> description (with its unit), in the experiment's order: summary.json's ``metrics``, then any
    other metric column of the ledger (described by its name)."""
    from ilcframe.recording.run import FIXED_COLUMNS

    declared = (run.summary or {}).get("metrics")
    out = {str(k): str(v) for k, v in declared.items()} if isinstance(declared, dict) else {}
    for column in run.metrics.columns:
        if column not in FIXED_COLUMNS and column not in out:
            out[str(column)] = str(column)
    return out


def primary_metric(run: Run) -> str | None:
    """The experiment's primary metric: run.json's ``primary_metric`` (sweep jobs record it), else summary.json's,
    else the first declared metric (the shipped experiments declare their primary first)."""
    metrics = declared_metrics(run)
    for candidate in (run.info.get("primary_metric"), (run.summary or {}).get("primary_metric")):
        if isinstance(candidate, str) and candidate in metrics:
            return candidate
    return next(iter(metrics), None)


def metric_groups(names: list[str], per_figure: int) -> list[list[str]]:
    """``names`` in consecutive groups of at most ``per_figure`` (one figure each)."""
    return [names[i : i + per_figure] for i in range(0, len(names), max(1, per_figure))]


def chosen_trials(ks: list[int], n: int = 3) -> list[int]:
    """Up to ``n`` trial numbers spread evenly over ``ks`` (first and last included), ascending."""
    if not ks:
        return []
    idx = np.unique(np.round(np.linspace(0, len(ks) - 1, max(1, min(n, len(ks))))).astype(int))
    return [ks[i] for i in idx]


def _info_entry(info: dict[str, Any], key: str, name: str) -> Any:
    table = info.get(key)
    return table.get(name) if isinstance(table, dict) else None


def signal_channels(record: TrialRecord, name: str) -> tuple[np.ndarray, list[str], list[str]] | None:
    """Signal ``name`` of ``record`` as columns: ``(values (N, c), c labels, c units)``; None for a signal that is
    not real-valued or has no channel.

    (N,) gives one column; (N, n) n columns; (N, a, b, ...) a*b*... columns (C order), labelled ``name[i,j]``.
    Labels come from ``record.info["channel_names"][name]`` and units from ``record.info["units"][name]`` (one
    unit, a list, or a comma-separated one per channel such as ``"m, m, rad"``) where the experiment gives them.
    """
    arr = np.asarray(record.signals[name])
    if arr.dtype.kind not in "biuf" or arr.ndim == 0:
        return None
    n = arr.shape[0]
    values = arr.reshape(n, -1).astype(float)
    c = values.shape[1]
    if c == 0:
        return None
    labels: list[str]
    names = _info_entry(record.info, "channel_names", name)
    try:
        flat = [str(x) for x in np.asarray(names, dtype=object).ravel()] if isinstance(names, (list, tuple)) else []
    except ValueError:  # a ragged nested list
        flat = []
    if len(flat) == c:
        labels = flat
    elif arr.ndim == 1:
        labels = [name]
    else:
        labels = [f"{name}[{','.join(map(str, idx))}]" for idx in np.ndindex(*arr.shape[1:])]
    unit = _info_entry(record.info, "units", name)
    if isinstance(unit, (list, tuple)) and len(unit) == c:
        units = [str(u) for u in unit]
    elif isinstance(unit, str):
        parts = [u.strip() for u in unit.split(",")]
        units = parts if c > 1 and len(parts) == c else [unit] * c
    else:
        units = [""] * c
    return values, labels, units


def rms(values: np.ndarray) -> np.ndarray:
    """RMS over time (axis 0) of (N, c) values, ignoring NaN: (c,)."""
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(values)
        sq = np.where(finite, values, 0.0) ** 2
        count = finite.sum(axis=0)
        return np.where(count > 0, np.sqrt(sq.sum(axis=0) / np.maximum(count, 1)), np.nan)


# ------------------------------------------------------------------------------------------------------ sweeps
def swept_keys(sweep: Sweep) -> list[str]:
    """The override keys whose value differs between the sweep's loaded jobs (all keys when none differs)."""
    keys = list(dict.fromkeys(k for ov in sweep.overrides.values() for k in ov))
    varying = [k for k in keys if len({repr(ov.get(k)) for ov in sweep.overrides.values()}) > 1]
    return varying or keys


def job_label(sweep: Sweep, job: str, keys: list[str]) -> str:
    """``key=value, ...`` of ``job``'s overrides among ``keys`` (the job's name when it has none)."""
    ov = sweep.overrides.get(job, {})
    return ", ".join(f"{k}={ov[k]}" for k in keys if k in ov) or f"job {job}"


def sweep_primary(sweep: Sweep) -> str | None:
    """The sweep's primary metric: the jobs table's (from the jobs' run.json), else the first loaded run's."""
    if "metric" in sweep.jobs:
        for metric in sweep.jobs["metric"]:
            if isinstance(metric, str):
                return metric
    return next((m for m in (primary_metric(r) for r in sweep.runs.values()) if m), None)


def best_job(sweep: Sweep, metric: str | None = None) -> str | None:
    """The loaded job whose last ``ok`` trial has the lowest ``metric`` (default: the sweep's primary); the first
    loaded job when none has a finite value; None for a sweep with no loaded job."""
    metric = metric or sweep_primary(sweep)
    best, best_value = None, math.inf
    for job, run in sweep.runs.items():
        ok = run.metrics[run.metrics.status == "ok"]
        if metric in ok and len(ok) and math.isfinite(value := float(ok[metric].iloc[-1])) and value < best_value:
            best, best_value = job, value
    return best if best is not None else next(iter(sweep.runs), None)


# ------------------------------------------------------------------------------------------------ command line
def _parser() -> argparse.ArgumentParser:
    paragraphs = (__doc__ or "").split("\n\n")
    usage = [x for x in paragraphs[1:] if not x.startswith("This module")]  # the examples and the rules
    p = argparse.ArgumentParser(
        prog="python -m ilcframe.notebook",
        description="Write an executed copy of one of ilcframe's analysis notebooks for a run dir or a sweep dir.",
        epilog="examples:\n" + "\n\n".join(usage).replace("``", ""),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("dir", metavar="RUN_OR_SWEEP_DIR", type=Path,
                   help="a run dir (holds run.json) or a sweep dir (holds sweep.json or job sub-dirs)")
    p.add_argument("--out", metavar="OUT.ipynb", type=Path, required=True,
                   help="where to write the executed notebook (its directory must exist)")
    p.add_argument("--notebook", metavar="NAME", choices=list(NOTEBOOKS), default="convergence",
                   help=f"which notebook: {', '.join(NOTEBOOKS)} (default convergence, the general one)")
    p.add_argument("--timeout", metavar="S", type=_positive_seconds, default=600.0,
                   help="seconds one cell may run (default 600)")
    return p


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def _check_input(args: argparse.Namespace) -> str:
    """The kind of ``args.dir`` ("run" or "sweep"); IlcError for what cannot work."""
    d: Path = args.dir
    if not d.is_dir():
        raise IlcError(f"{d} does not exist or is not a directory (give a run dir or a sweep dir)")
    kind = dir_kind(d)
    if kind is None:
        raise IlcError(f"{d} is neither a run dir (no {RUN_JSON}) nor a sweep dir (no {SWEEP_MANIFEST}, no job "
                       f"sub-directory with {RUN_JSON})")
    out: Path = args.out
    if out.is_dir():
        raise IlcError(f"--out {out} is a directory; give a file name such as {out / 'analysis.ipynb'}")
    if not out.parent.is_dir():
        raise IlcError(f"--out {out}: its directory {out.parent} does not exist (create it first)")
    prefix = AREA_EXPERIMENTS.get(args.notebook)
    experiment = _experiment_of(d, kind)
    if prefix is not None and not (experiment or "").startswith(prefix):
        raise IlcError(f"the {args.notebook} notebook reads {prefix}* runs; {d} holds a {experiment!r} "
                       f"{kind}: leave out --notebook for the general one")
    return kind


def _run_dirs(d: Path, kind: str) -> list[Path]:
    """``[d]`` for a run; a sweep's job dirs holding run.json, in Hydra's job order (0, 1, ..., 10)."""
    if kind == "run":
        return [d]
    from ilcframe.runner.sweep.load import job_order

    return sorted((p.parent for p in d.glob(f"*/{RUN_JSON}")), key=job_order)


def _experiment_of(d: Path, kind: str) -> str | None:
    for run_dir in _run_dirs(d, kind):
        experiment = peek_run_json(run_dir).get("experiment")
        if isinstance(experiment, str):
            return experiment
    return None


def _check_extras() -> None:
    missing = [m for m in NEEDS if importlib.util.find_spec(m) is None]
    if missing:
        raise IlcError(f"executing a notebook needs {', '.join(NEEDS)}; missing: {', '.join(missing)}. "
                       f"Install them with: pip install 'ilcframe[{EXTRA}]'")


def _kernel_env(name: str, d: Path, kind: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ENV_VARS and k != "MPLBACKEND"}  # inline figures
    d = d.resolve()
    if name == "tendon_finger":
        env["ILCFRAME_TENDON_RUNS"] = os.pathsep.join(map(str, _run_dirs(d, kind)))
    else:
        env["ILCFRAME_RUN" if kind == "run" else "ILCFRAME_SWEEP"] = str(d)
    return env


def _inject_parameters(nb: Any, d: Path, kind: str) -> None:
    """After the cell tagged ``parameters``, a cell setting RUN_DIR / SWEEP_DIR to ``d`` (papermill's convention)."""
    import nbformat

    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code" and "parameters" in cell.get("metadata", {}).get("tags", []):
            run, sweep = (str(d.resolve()), None) if kind == "run" else (None, str(d.resolve()))
            source = f"# Parameters set by python -m ilcframe.notebook\nRUN_DIR = {run!r}\nSWEEP_DIR = {sweep!r}"
            tag = "injected-parameters"
            new = nbformat.v4.new_code_cell(source, metadata={"tags": [tag]}, id=tag)
            nb.cells.insert(i + 1, new)
            return


def _kernel_manager_class() -> type:
    """An AsyncKernelManager whose kernel is ipykernel in this interpreter (not whatever a user's ``python3``
    kernelspec points at), over CurveZMQ-encrypted TCP where ipykernel and jupyter_client support it."""
    from ipykernel.kernelspec import get_kernel_dict
    from jupyter_client.kernelspec import KernelSpec
    from jupyter_client.manager import AsyncKernelManager

    class ThisInterpreter(AsyncKernelManager):
        def __init__(self, **kw: Any):
            super().__init__(**kw)
            if self.has_trait("transport_encryption"):
                self.transport_encryption = "auto"

        @property
        def kernel_spec(self) -> KernelSpec:
            if self._kernel_spec is None:
                spec = {k: v for k, v in get_kernel_dict().items() if KernelSpec.class_traits().get(k)}
                self._kernel_spec = KernelSpec(resource_dir="", **spec)
            return self._kernel_spec

    return ThisInterpreter


def _first_line(cell: Any) -> str:
    lines = [x for x in cell.source.splitlines() if x.strip() and not x.startswith("%")]
    line = lines[0].strip() if lines else ""
    return line if len(line) <= 60 else line[:57] + "..."


def _write(nb: Any, out: Path) -> None:
    import nbformat

    text = nbformat.writes(nb)
    write_bytes_atomic(out, (text if text.endswith("\n") else text + "\n").encode())


def execute(name: str, d: Path, kind: str, out: Path, timeout: float) -> int:
    """Execute notebook ``name`` on ``d`` cell by cell and write it to ``out``; NotebookError (after writing the
    partly executed notebook) when a cell fails. Returns the number of figures in the written notebook."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

    src = notebook_path(name)
    nb = nbformat.read(str(src), as_version=4)
    _inject_parameters(nb, d, kind)
    nb.metadata["ilcframe"] = {"notebook": name, "source": str(src), kind: str(d.resolve())}
    client = NotebookClient(nb, timeout=timeout, kernel_name="python3", allow_errors=False,
                            kernel_manager_class=_kernel_manager_class(),
                            resources={"metadata": {"path": str(Path.cwd())}})
    code = [i for i, c in enumerate(nb.cells) if c.cell_type == "code"]
    failure: str | None = None
    with contextlib.ExitStack() as stack:
        try:
            stack.enter_context(client.setup_kernel(env=_kernel_env(name, d, kind)))
            info = client.wait_for_reply(client.kc.kernel_info())
        except (RuntimeError, TimeoutError, OSError) as e:
            raise NotebookError(f"{src.name}: the kernel ({sys.executable} -m ipykernel_launcher) did not start: "
                                f"{type(e).__name__}: {e}") from e
        if info is not None and "language_info" in info["content"]:
            nb.metadata["language_info"] = info["content"]["language_info"]
        for n, i in enumerate(code, start=1):
            cell = nb.cells[i]
            where = f"cell {i + 1}" + (f" [{cell.id}]" if cell.get("id") else "") + f" ({_first_line(cell)!r})"
            print(f"[{n}/{len(code)}] {where}", file=sys.stderr, flush=True)
            try:
                client.execute_cell(cell, i, execution_count=n)
            except CellTimeoutError:
                failure = f"{where} ran past --timeout {timeout:g} s"
            except DeadKernelError as e:
                failure = f"the kernel died in {where} ({e})"
            except CellExecutionError as e:
                failure = f"{where} raised {e.ename}: {str(e.evalue).splitlines()[0] if e.evalue else ''}".rstrip()
            except KeyboardInterrupt:
                failure = f"interrupted (Ctrl-C) in {where}"
            if failure:
                break
    _write(nb, out)
    if failure:
        raise NotebookError(f"{src.name}: {failure}; the partly executed notebook is in {out}")
    return sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code" for o in c.outputs)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        kind = _check_input(args)
        _check_extras()
        t0 = time.perf_counter()
        figures = execute(args.notebook, args.dir, kind, args.out, args.timeout)
    except NotebookError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except IlcError as e:
        print(f"error: {e}", file=sys.stderr)
        if os.environ.get("ILCFRAME_DEBUG"):
            raise
        return 2
    print(f"wrote {args.out} ({args.notebook} on the {kind} {args.dir}: {figures} figures, "
          f"{time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
