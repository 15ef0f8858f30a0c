"""``python -m ilcframe.learning check`` (ilcframe.learning.check): its predictions agree with real finger campaigns
of the same config in both directions (monotone: the error falls; divergent: it grows), its numbers agree with
independent frequency-domain and lifted computations, it refuses learners that are not linear, and its command
line reports bad input with exit status 2.

A short finger task (0.8 s, N = 161 samples) keeps every check well under a second."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest
from _support import compose_config

from ilcframe.errors import ConfigError
from ilcframe.experiment import build_experiment, register_experiment
from ilcframe.finger.model import closed_loop_model
from ilcframe.learning import check
from ilcframe.learning.__main__ import main
from ilcframe.learning.convergence import analyze_convergence, p_type_learning_matrix
from ilcframe.learning.frequency import convergence_curve, freqresp_ss
from ilcframe.learning.qfilter import ZeroPhaseLowPass
from ilcframe.learning.registry import LawSpec, PlantModel, register_law
from ilcframe.runner.seeding import trial_rng

SHORT = ["experiment=finger", "task.hold_before=0.1", "task.move_time=0.5", "task.hold_after=0.2"]
N_SHORT = 161  # 0.8 s at control_dt = 5 ms, both ends included
NO_Q = "learner.q_filter.cutoff_hz=null"


def _checked(overrides: list[str]):
    """(the check's result, the experiment it checked), both from one composed config."""
    cfg = compose_config([*SHORT, *overrides])
    exp = build_experiment(cfg)
    return check.check_experiment(exp, cfg.learner.name), exp


def _error_norms(exp, n_trials: int) -> np.ndarray:
    """||e_k||_2 of the error signal the learner learns from, trials 1..n_trials (run_trial then learner.update)."""
    key = exp.plant_model().error_signal
    memory, norms = exp.learner.initial(), []
    for k in range(1, n_trials + 1):
        record = exp.run_trial(memory, k, trial_rng(0, k))
        assert record.status == "ok"
        norms.append(float(np.linalg.norm(record.signals[key])))
        memory = exp.learner.update(memory, record, k)
    return np.array(norms)


# ------------------------------------------------------------------------------------- predictions vs campaigns


def test_a_law_predicted_monotone_lowers_the_campaigns_error_every_trial():
    result, exp = _checked(["learner.kLD=20", NO_Q])  # PD-type with enough D lead: c(w) < 1 up to Nyquist
    assert result.n_samples == N_SHORT and result.law == "pd_type"
    assert result.verdict == "monotone", result.verdict_text
    assert 0 < result.margin < 0.01 and result.lifted.norm_2 < 1 and result.lifted.spectral_radius < 1
    norms = _error_norms(exp, 6)
    assert np.all(np.diff(norms) < 0), norms
    assert norms[-1] < 0.05 * norms[0], norms


def test_a_law_predicted_divergent_makes_the_campaigns_error_grow():
    result, exp = _checked(["learner.name=p_type", "learner.kLP=1000", NO_Q])  # |1 - kLP C B| = 1.46
    assert result.verdict == "diverges", result.verdict_text
    assert result.lifted.spectral_radius > 1.4 and result.margin < -100 and result.peak_hz == 0.0
    norms = _error_norms(exp, 4)
    assert norms[1] > 100 * norms[0] and norms[2] > norms[1], norms
    assert np.all(norms[1:] > 100 * norms[0]), norms


def test_the_default_converges_and_its_lifted_growth_is_the_q_filters_record_ends():
    result, exp = _checked([])
    assert result.law == "pd_type" and result.margin > 0.1  # the interior: monotone in the frequency domain
    lifted = result.lifted
    assert result.verdict == "converges_not_monotone", result.verdict_text
    assert lifted.spectral_radius < 1 <= lifted.norm_2 and lifted.q_norm_2 > 1.5  # odd padding: ||Q||_2 ~ 2
    assert lifted.frame == "full" and "record's ends" in result.verdict_text
    norms = _error_norms(exp, 6)
    assert np.all(np.diff(norms) < 0) and norms[-1] < 0.3 * norms[0], norms


# ------------------------------------------------------------------------------ the numbers, computed another way


def _finger_G_w(w: np.ndarray) -> np.ndarray:
    A, B, C, D = closed_loop_model(5e-3, 0.05, 2.0, 0.1, 0.005)  # the finger's default model section
    return freqresp_ss(A, B, C, D, w)[:, 0, 0]


def test_p_type_without_q_matches_the_analytic_curve_and_the_lifted_matrix():
    kLP = 0.5
    result, exp = _checked(["learner.name=p_type", f"learner.kLP={kLP}", NO_Q])
    w = 2 * np.pi * result.freq_hz * result.dt
    expected = convergence_curve(_finger_G_w(w), kLP * np.exp(1j * w))  # L(z) = kLP z: e(t+1)
    np.testing.assert_allclose(result.curve, expected, atol=1e-5)  # G: its first 160 Markov parameters
    G = exp.plant_model().lifted_model()
    report = analyze_convergence(G, p_type_learning_matrix(N_SHORT - 1, kLP))
    assert result.lifted.frame == "reachable" and result.lifted.size == N_SHORT - 1
    assert result.lifted.spectral_radius == pytest.approx(report.spectral_radius, rel=1e-9)
    assert result.lifted.norm_2 == pytest.approx(report.norm_2, rel=1e-9)
    assert result.lifted.error_norm_2 == pytest.approx(report.error_norm_2, rel=1e-6)
    assert result.lifted.eig_method.startswith("block-triangular(1)")


def test_the_probed_q_is_the_q_filter_and_the_curve_its_frequency_response():
    result, exp = _checked([])  # pd_type kLP = 1, kLD = 1.5, Q: order 2 at 5 Hz
    plant = exp.plant_model()
    ops = check.probe_learner(exp.learner, plant, "pd_type")
    np.testing.assert_allclose(ops.Q, ZeroPhaseLowPass(2, 5.0, 200.0).lifted(N_SHORT), atol=1e-12)
    w = 2 * np.pi * result.freq_hz * result.dt
    z = np.exp(1j * w)
    expected = convergence_curve(_finger_G_w(w), (1.0 + 1.5) * z - 1.5, ZeroPhaseLowPass(2, 5.0, 200.0).magnitude(
        result.freq_hz))
    np.testing.assert_allclose(result.curve, expected, atol=2e-3)  # mid-record taps of an 161-sample record
    assert result.peak_hz == pytest.approx(2.93, abs=0.2)


# ----------------------------------------------------------------------------------------- what it refuses


def _toy_plant(n: int = 40) -> PlantModel:
    h = 0.1 * 0.8 ** np.arange(n - 1)  # a stable first-order plant, u(t) -> y(t + 1)
    G = np.array([[h[i - j] if i >= j else 0.0 for j in range(n - 1)] for i in range(n - 1)])
    return PlantModel(n_samples=n, n_inputs=1, dt=0.01, shift=1, lifted=G)


@dataclass(frozen=True)
class ToyLearner:
    """u_{k+1}(t) = u_k(t) + 2 e_k(t+1), then ``kind`` breaks linearity (or not)."""

    kind: str = "linear"
    n: int = 40

    def initial(self):
        memory = {"feedforward": np.zeros((self.n, 1))}
        if self.kind == "two_trials":
            memory["previous_error"] = np.zeros((self.n, 1))
        return memory

    def update(self, memory, record, k):
        u, e = memory["feedforward"], record.signals["error"]
        nxt = u + 2.0 * np.concatenate([e[1:], e[-1:]])
        if self.kind == "saturating":  # a bounded update, as a torque limit would make it
            nxt = np.clip(nxt, -50.0, 50.0)  # never reached at input scales 1e-3 and 1
        elif self.kind == "affine":
            nxt = nxt + 0.1
        elif self.kind == "trial_dependent":
            nxt = u + (nxt - u) / k
        elif self.kind == "two_trials":  # also learns from the trial before
            nxt = nxt + 0.5 * memory["previous_error"]
            return {"feedforward": nxt, "previous_error": e.copy()}
        return {"feedforward": nxt}


def test_a_linear_toy_learner_is_checked():
    result = check.check_learner(ToyLearner(), _toy_plant(), "toy")
    assert result.linearity_defect < 1e-12 and result.lifted.frame == "reachable"
    assert result.lifted.spectral_radius == pytest.approx(abs(1 - 2 * 0.1), rel=1e-9)  # 1 - kLP C B


@pytest.mark.parametrize(("kind", "why"), [("saturating", "scale 1000"), ("affine", "affine"),
                                           ("trial_dependent", "trial index"), ("two_trials", "several past trials")])
def test_a_learner_that_is_not_linear_is_refused_naming_the_law(kind, why):
    with pytest.raises(ConfigError, match="not linear") as info:
        check.check_learner(ToyLearner(kind), _toy_plant(), f"toy_{kind}")
    assert f"'toy_{kind}'" in str(info.value) and why in str(info.value)
    assert info.value.key == "learner.name"


def test_the_line_search_law_is_refused():
    cfg = compose_config([*SHORT, "learner.name=steepest_descent"])
    with pytest.raises(ConfigError, match=r"'steepest_descent' is not linear.*superposition"):
        check.check_config(cfg)


def test_a_plant_without_a_lifted_model_or_an_experiment_without_a_plant_model_is_refused():
    plant = PlantModel(n_samples=40, n_inputs=1, dt=0.01, shift=1)
    with pytest.raises(ConfigError, match=r"no lifted model.*the check needs one"):
        check.check_learner(ToyLearner(), plant, "toy", "toy_experiment")

    class NoModel:
        name, learner = "toy_no_model", ToyLearner()

    with pytest.raises(ConfigError, match="'toy_no_model' declares no plant model"):
        check.check_experiment(NoModel())


# --------------------------------------------------------------------------------------------- command line


@register_experiment("check_test_no_model")
def _no_model(cfg):
    class NoModel:
        name, learner = "check_test_no_model", ToyLearner()

    return NoModel()


@dataclass(frozen=True)
class SaturatingConfig:
    name: str = "check_test_saturating"


SATURATING = register_law(LawSpec("check_test_saturating", SaturatingConfig,
                                  lambda cfg, plant: ToyLearner("saturating", plant.n_samples)))


def test_the_command_prints_the_check_and_draws_it(tmp_path):
    out = tmp_path / "fig.png"
    p = subprocess.run([sys.executable, "-m", "ilcframe.learning", "check", *SHORT, "--json", "--out", str(out)],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120,
                       env={**os.environ, "MPLBACKEND": "Agg"})
    assert p.returncode == 0, p.stderr
    report = json.loads(p.stdout)
    assert report["experiment"] == "finger" and report["law"] == "pd_type" and report["n_samples"] == N_SHORT
    assert report["verdict"] == "converges_not_monotone" and report["margin"] > 0
    assert report["lifted"]["spectral_radius"] < 1 and report["figure"] == str(out.resolve())
    assert out.stat().st_size > 10_000


def test_the_text_report_and_its_default_figure(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["check", *SHORT, "learner.name=p_type", "learner.kLP=1000", NO_Q]) == 0
    text = capsys.readouterr().out
    for part in ("learner p_type", f"N = {N_SHORT}", "max 499", "at 0 Hz", "margin -498", "spectral radius 1.45",
                 "2-norm", "verdict: diverges"):
        assert part in text, (part, text)
    assert (tmp_path / "learning_check_finger_p_type.png").is_file()
    assert main(["check", *SHORT, "--no-lifted"]) == 0
    text = capsys.readouterr().out
    assert "lifted: skipped" in text and "verdict: monotone in the frequency domain" in text


@pytest.mark.parametrize(("args", "says"), [
    (["experiment=no_such_experiment"], "no config named 'no_such_experiment'"),
    ([*SHORT, "learner.kLP=abc"], "learner.kLP"),
    ([*SHORT, "task.no_such_key=1"], "task.no_such_key"),
    ([*SHORT, "learner.name=check_test_saturating"], "'check_test_saturating' is not linear"),
    ([*SHORT, "experiment_name=check_test_no_model"], "declares no plant model"),
])
def test_bad_input_is_one_error_line_and_exit_status_2(args, says, tmp_path, capsys):
    assert main(["check", *args, "--out", str(tmp_path / "f.png")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and says in err and "Traceback" not in err, err
    assert not (tmp_path / "f.png").exists()


def test_no_arguments_or_help_lists_the_commands(capsys):
    assert main([]) == 0
    assert "check" in capsys.readouterr().out
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "check" in out and "usage: python -m ilcframe.learning" in out
    with pytest.raises(SystemExit):
        main(["check", "--help"])
    assert "--no-lifted" in capsys.readouterr().out

