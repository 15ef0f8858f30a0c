"""ilcframe.notebook's helpers (how the notebooks read a run as it declares itself) and how the notebooks ship."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pandas as pd
import pytest
from _support import ROOT

from ilcframe import notebook
from ilcframe.recording.run import Run
from ilcframe.signals import TrialRecord

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def _record(signals, info=None):
    n = next(iter(signals.values())).shape[0]
    return TrialRecord(t=np.arange(n) * 0.1, signals=signals, metrics={}, info=info or {})


def test_signal_channels_of_every_dimensionality():
    x = np.arange(24, dtype=float).reshape(4, 2, 3)
    rec = _record({"s": np.arange(4.0), "m": x[:, 0, :], "cube": x, "i": np.arange(4), "b": np.ones(4, bool)},
                  {"units": {"s": "m", "m": "m, m, rad", "cube": "N"}})
    values, labels, units = notebook.signal_channels(rec, "s")
    assert values.shape == (4, 1) and labels == ["s"] and units == ["m"]
    values, labels, units = notebook.signal_channels(rec, "m")
    assert values.shape == (4, 3) and labels == ["m[0]", "m[1]", "m[2]"] and units == ["m", "m", "rad"]
    values, labels, units = notebook.signal_channels(rec, "cube")
    assert values.shape == (4, 6) and labels[0] == "cube[0,0]" and labels[-1] == "cube[1,2]" and units == ["N"] * 6
    np.testing.assert_array_equal(values, x.reshape(4, 6))  # C order: cube[i, j] is column 3 i + j
    assert notebook.signal_channels(rec, "i")[0].dtype == float
    assert notebook.signal_channels(rec, "b")[2] == [""]


def test_signal_channels_uses_the_recorded_channel_names_and_skips_what_cannot_be_drawn():
    rec = _record({"q": np.zeros((3, 2)), "c": np.zeros(3, complex), "empty": np.zeros((3, 0))},
                  {"channel_names": {"q": ["left", "right"], "c": ["x"]}, "units": {"q": ["rad", "rad/s"]}})
    assert notebook.signal_channels(rec, "q")[1:] == (["left", "right"], ["rad", "rad/s"])
    assert notebook.signal_channels(rec, "c") is None and notebook.signal_channels(rec, "empty") is None
    wrong = _record({"q": np.zeros((3, 2))}, {"channel_names": {"q": ["only one"]}})
    assert notebook.signal_channels(wrong, "q")[1] == ["q[0]", "q[1]"]


def _run(info, summary, columns):
    metrics = pd.DataFrame({"status": ["ok"], **{c: [1.0] for c in columns}, "wall_s": [0.1], "fault": [None]},
                           index=pd.Index([1], name="k"))
    return Run(path=ROOT, info=info, ledger={1: {}}, metrics=metrics, summary=summary)


def test_declared_metrics_and_the_primary_metric():
    summary = {"metrics": {"a_m": "A, m", "b_rad": "B, rad"}}
    run = _run({}, summary, ["a_m", "b_rad", "extra"])
    assert notebook.declared_metrics(run) == {"a_m": "A, m", "b_rad": "B, rad", "extra": "extra"}
    assert notebook.primary_metric(run) == "a_m"  # no record of it: the first declared
    assert notebook.primary_metric(_run({"primary_metric": "b_rad"}, summary, ["a_m", "b_rad"])) == "b_rad"
    assert notebook.primary_metric(_run({"primary_metric": "gone"}, summary, ["a_m"])) == "a_m"
    assert notebook.primary_metric(_run({}, {"primary_metric": "b_rad", **summary}, ["a_m"])) == "b_rad"
    assert notebook.declared_metrics(_run({}, None, ["x"])) == {"x": "x"}  # a run without summary.json yet


def test_groups_and_chosen_trials():
    assert notebook.metric_groups(list("abcdefg"), 6) == [list("abcdef"), ["g"]]
    assert notebook.chosen_trials([1, 2, 3, 4, 5, 6, 7], 3) == [1, 4, 7]
    assert notebook.chosen_trials([4, 9], 3) == [4, 9] and notebook.chosen_trials([], 3) == []
    assert notebook.chosen_trials(list(range(1, 101)), 60)[-1] == 100
    np.testing.assert_allclose(notebook.rms(np.array([[3.0, np.nan], [4.0, 1.0]])), [np.sqrt(12.5), 1.0])


def test_dir_kind(tmp_path):
    run, sweep, manifest, odd = (tmp_path / n for n in ("run", "sweep", "manifest", "odd"))
    (run).mkdir()
    (run / "run.json").write_text("{}")
    (sweep / "0").mkdir(parents=True)
    (sweep / "0" / "run.json").write_text("{}")
    manifest.mkdir()
    (manifest / "sweep.json").write_text(json.dumps({"jobs": []}))
    (odd / "logs").mkdir(parents=True)
    assert [notebook.dir_kind(d) for d in (run, sweep, manifest, odd, tmp_path / "none")] == [
        "run", "sweep", "sweep", None, None]


def test_the_notebooks_ship_in_the_package():
    setuptools = PYPROJECT["tool"]["setuptools"]
    assert "ilcframe.analysis" in setuptools["packages"]
    assert setuptools["package-dir"]["ilcframe.analysis"] == "analysis"
    assert "*.ipynb" in setuptools["package-data"]["ilcframe.analysis"]
    assert notebook.notebook_dir() == ROOT / "analysis"  # a checkout: the top-level analysis/
    for name, file in notebook.NOTEBOOKS.items():
        assert notebook.notebook_path(name) == ROOT / "analysis" / file and (ROOT / "analysis" / file).is_file()
    with pytest.raises(notebook.IlcError, match="unknown notebook"):
        notebook.notebook_path("nope")
    extras = PYPROJECT["project"]["optional-dependencies"]
    needs = {r.split(">")[0] for r in extras["analysis"]}
    assert needs == set(notebook.NEEDS) and needs <= {r.split(">")[0] for r in extras["test"]}
