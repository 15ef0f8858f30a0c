"""Model-free gradient ILC (ilcframe.learning.model_free) on a lifted LTI plant simulated here: the probes measure
G^T e and the line-search step that matrix products give, the error falls every iteration, it converges with
measurement noise, and a resumed learner continues bit-identically."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest

from ilcframe.config.sections import typed_section
from ilcframe.errors import ConfigError
from ilcframe.learning import registry
from ilcframe.learning.learners import QFilterConfig
from ilcframe.learning.lifted import lifted_matrix
from ilcframe.learning.model_free import MODEL_FREE, ModelFreeConfig, build_model_free
from ilcframe.learning.qfilter import ZeroPhaseLowPass
from ilcframe.learning.registry import PlantModel, make_learner
from ilcframe.signals import TrialRecord

N, SHIFT, DT = 30, 1, 0.01
A = np.array([[0.9, 0.2], [-0.1, 0.7]])  # poles 0.8 +- 0.1j
B = np.array([[1.0], [0.5]])
C = np.array([[1.0, 0.0]])  # C B = 1: relative degree 1
G = lifted_matrix(A, B, C, None, N - SHIFT, relative_degree_shift=SHIFT)  # u(0..N-2) -> y(1..N-1)
T = np.arange(N) * DT
R = np.sin(np.pi * T / T[-1]) ** 2  # the reference
D = 0.3 * np.cos(7 * T)  # a disturbance that repeats every trial (with the free response it cancels in the probes)


def plant(**kw) -> PlantModel:
    return PlantModel(n_samples=N, n_inputs=1, dt=DT, shift=SHIFT, **kw)


def config(**kw) -> ModelFreeConfig:
    return ModelFreeConfig(q_filter=QFilterConfig(cutoff_hz=None), **kw)


def trial(u: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
    """The error (N, 1) of one trial: e = r - d - y, y(1..N-1) = G u(0..N-2), y(0) = 0 (x(0) = 0)."""
    y = np.concatenate([[0.0], G @ u[:N - SHIFT, 0]])
    e = (R - D - y)[:, None]
    return e if noise is None else e + noise[:, None]


def record(e: np.ndarray) -> TrialRecord:
    return TrialRecord(t=T, signals={"error": e}, metrics={})


def run(learner, memory, k, noise=None):
    e = trial(memory["feedforward"], noise)
    return learner.update(memory, record(e), k), e


def test_the_phases_advance_nominal_adjoint_probe_step_probe_nominal():
    learner = build_model_free(config(), plant())
    memory = learner.initial()
    phases = [int(memory["model_free_phase"])]
    for k in range(1, 7):
        memory, _ = run(learner, memory, k)
        phases.append(int(memory["model_free_phase"]))
    assert phases == [0, 1, 2, 0, 1, 2, 0]


def test_the_probes_apply_the_documented_perturbations():
    # adjoint probe: u_k + eps1 rev(e_k) on the window, eps1 making its RMS probe_scale * max(rms(u_k), floor)
    cfg = config(probe_scale=0.2, probe_floor=0.05)
    learner = build_model_free(cfg, plant())
    memory = learner.initial()
    memory, e_k = run(learner, memory, 1)
    u_k = memory["model_free_u"][:, 0]
    du = memory["feedforward"][:, 0] - u_k
    assert np.all(u_k == 0)
    rev = e_k[SHIFT:, 0][::-1]
    eps1 = float(memory["model_free_eps"])
    np.testing.assert_allclose(du[:N - SHIFT], eps1 * rev, rtol=0, atol=1e-15)
    assert du[-1] == du[-2]  # the last input, which reaches no recorded error, continues the window's last change
    assert np.sqrt(np.mean(du[:N - SHIFT] ** 2)) == pytest.approx(0.2 * 0.05, rel=1e-12)  # u_1 = 0: the floor
    # step probe: u_k + eps2 g, of the same RMS size
    memory, _ = run(learner, memory, 2)
    du = memory["feedforward"][:N - SHIFT, 0] - u_k[:N - SHIFT]
    np.testing.assert_allclose(du, float(memory["model_free_eps"]) * memory["model_free_g"][:, 0], atol=1e-15)
    assert np.sqrt(np.mean(du**2)) == pytest.approx(0.2 * 0.05, rel=1e-12)


def _one_iteration(learner, memory, k0):
    memory, e_k = run(learner, memory, k0)
    u_k = memory["model_free_u"].copy()
    memory, _ = run(learner, memory, k0 + 1)
    g = memory["model_free_g"][:, 0].copy()
    memory, _ = run(learner, memory, k0 + 2)
    return memory, u_k[:, 0], e_k[:, 0], g


def test_the_probed_gradient_is_G_transpose_e_and_the_update_the_exact_line_search():
    learner = build_model_free(config(), plant())
    memory = learner.initial()
    for it in range(4):  # from u = 0 and from learned inputs
        memory, u_k, e_k, g = _one_iteration(learner, memory, 3 * it + 1)
        ref_g = G.T @ e_k[SHIFT:]  # the adjoint by matrix product
        assert np.max(np.abs(g - ref_g)) < 1e-9 * np.max(np.abs(ref_g))
        beta = (ref_g @ ref_g) / np.sum((G @ ref_g) ** 2)
        assert float(memory["model_free_step"]) == pytest.approx(beta, rel=1e-9)
        u_next = memory["feedforward"][:, 0]
        np.testing.assert_allclose(u_next[:N - SHIFT], u_k[:N - SHIFT] + beta * ref_g, rtol=0,
                                   atol=1e-9 * np.max(np.abs(u_next)))
        assert u_next[-1] - u_k[-1] == pytest.approx(beta * ref_g[-1], rel=1e-9)


def test_step_scale_scales_the_step_and_the_q_filter_filters_the_update():
    cfg = ModelFreeConfig(step_scale=0.5, q_filter=QFilterConfig(cutoff_hz=10.0, order=2))
    learner = build_model_free(cfg, plant())
    memory, u_k, e_k, _ = _one_iteration(learner, learner.initial(), 1)
    ref_g = G.T @ e_k[SHIFT:]
    beta = 0.5 * (ref_g @ ref_g) / np.sum((G @ ref_g) ** 2)
    unfiltered = u_k.copy()
    unfiltered[:N - SHIFT] += beta * ref_g
    unfiltered[N - SHIFT:] += beta * ref_g[-1]
    expected = ZeroPhaseLowPass(order=2, cutoff_hz=10.0, fs_hz=1 / DT)(unfiltered)
    np.testing.assert_allclose(memory["feedforward"][:, 0], expected, rtol=0, atol=1e-9 * np.max(np.abs(expected)))


def test_the_error_falls_every_iteration_on_the_noise_free_plant():
    learner = build_model_free(config(), plant())
    memory = learner.initial()
    norms = []
    for it in range(20):
        memory, _, e_k, _ = _one_iteration(learner, memory, 3 * it + 1)
        norms.append(np.linalg.norm(e_k[SHIFT:]))
    assert np.all(np.diff(norms) < 0)
    assert norms[-1] < 0.1 * norms[0]  # measured: 2.76 -> 0.115 in 20 iterations (60 trials)


def test_with_measurement_noise_it_still_converges_to_the_noise_level():
    # noise of std sigma = 0.01 (1 % of the reference's peak) on every measured error sample, in all three
    # rollouts. The gradient's relative error is about sigma / rms(probe response), constant as e shrinks (eps1
    # grows as 1 / rms(e)), so the iteration keeps descending until the nominal error it learns from is noise:
    # the noise-free error of the learned input (what the noise hides) falls from 0.51 RMS to the noise level.
    sigma = 0.01
    rng = np.random.default_rng(0)
    learner = build_model_free(config(probe_scale=0.1, probe_floor=0.1), plant())
    memory = learner.initial()
    true_rms = []
    for k in range(1, 3 * 200 + 1):
        if int(memory["model_free_phase"]) == 0:
            true_rms.append(np.sqrt(np.mean(trial(memory["feedforward"])[SHIFT:] ** 2)))
        memory, _ = run(learner, memory, k, sigma * rng.standard_normal(N))
    last = np.array(true_rms[150:])
    assert true_rms[0] > 50 * sigma
    # measured (seed 0): mean 0.0046, max 0.0091 over iterations 151..200; over seeds 0..9 the max is 0.0069..0.0113
    assert last.mean() < sigma and last.max() < 2 * sigma


def test_a_resumed_learner_continues_bit_identically():
    rng = np.random.default_rng(1)
    noises = [1e-3 * rng.standard_normal(N) for _ in range(9)]
    cfg = ModelFreeConfig(q_filter=QFilterConfig(cutoff_hz=15.0))
    straight = build_model_free(cfg, plant())
    memory = straight.initial()
    for k, v in enumerate(noises, 1):
        memory, _ = run(straight, memory, k, v)

    resumed_memory = build_model_free(cfg, plant()).initial()
    for k, v in enumerate(noises, 1):
        learner = build_model_free(cfg, plant())  # a fresh process: only the saved memory carries over
        buf = io.BytesIO()
        np.savez(buf, **resumed_memory)
        buf.seek(0)
        with np.load(buf) as f:
            loaded = {name: f[name] for name in f.files}
        resumed_memory, _ = run(learner, loaded, k, v)
    assert set(resumed_memory) == set(memory)
    for name in memory:
        assert resumed_memory[name].dtype == memory[name].dtype and resumed_memory[name].shape == memory[name].shape
        assert resumed_memory[name].tobytes() == memory[name].tobytes(), name


def test_the_memory_keeps_initial_shapes_and_dtypes():
    learner = build_model_free(config(), plant())
    memory = learner.initial()
    spec = {name: (v.shape, v.dtype) for name, v in memory.items()}
    assert spec["model_free_phase"] == ((), np.dtype(np.int64))
    for k in range(1, 7):
        memory, _ = run(learner, memory, k)
        assert {name: (v.shape, v.dtype) for name, v in memory.items()} == spec


def test_a_mimo_plant_is_refused_saying_why(monkeypatch):
    monkeypatch.setitem(registry._REGISTRY, "model_free", MODEL_FREE)
    with pytest.raises(ConfigError) as e:
        make_learner(ModelFreeConfig(), PlantModel(n_samples=N, n_inputs=2, dt=DT, shift=1))
    assert "config key 'learner.name'" in str(e.value) and "J G J = G^T" in str(e.value)
    with pytest.raises(ConfigError, match="p = 2 outputs"):
        build_model_free(ModelFreeConfig(), PlantModel(n_samples=N, n_inputs=1, n_outputs=2, dt=DT, shift=1))
    assert not MODEL_FREE.needs_model  # a plant with no lifted model is fine
    make_learner(ModelFreeConfig(), plant())


@pytest.mark.parametrize("key, value", [("probe_scale", 0.0), ("probe_scale", 1.5), ("probe_floor", 0.0),
                                        ("step_scale", 0.0), ("step_scale", 1.2), ("name", "model_fre")])
def test_a_bad_value_is_refused_naming_its_key(key, value):
    with pytest.raises(ConfigError, match=re.escape(f"config key 'learner.{key}'")):
        typed_section({key: value}, ModelFreeConfig, "learner")
