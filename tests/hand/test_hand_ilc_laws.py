"""Experiment ``hand_ilc``'s learners through the learner factory: the lifted model of the believed loop against
finite differences of the hand's own simulation of the model, the laws ``learner.name`` picks learning on the index
finger, and the section refusing another law's key by name.

Finite differences: the plant is set to the controllers' model (mass_scale 1, no friction) and integrated tightly
(DOP853, rtol 1e-9, atol 1e-11); one feedforward sample of one joint is moved by +-1e-4 N m (central differences,
so the second-order term of M(q)^-1 cancels) and the change of q(1 .. N-1) is compared with G's column. Measured
(1.5 s task, 10 ms grid): G along the reference agrees to 3e-7 .. 3e-6 of the column's peak once the initial
transient (q(0) = 0, q_d(0) != 0) has died out (t >= 1 s; at t = 0.2 s it is 2 % off, M(q) there is not M(q_d)),
the lifted model along the model's own path to 1e-5 from the first samples (u(3)).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from _support import compose_config

from ilcframe.errors import ConfigError
from ilcframe.experiment import build_experiment
from ilcframe.hand.ilc_model import PDTypeInertiaConfig, check_lifted_size, interpolation_weights
from ilcframe.hand.signal import UniformSignal
from ilcframe.learning.registry import PlantModel, build_learner, law_spec

INDEX = ["experiment=hand_ilc", "hand.active=[index]"]
MODEL_PLANT = ["hand.plant.mass_scale=1.0", "hand.plant.viscous_friction=0.0", "hand.sim.method=DOP853",
               "hand.sim.rtol=1e-9", "hand.sim.atol=1e-11"]
STEP = 1e-4  # N m


@pytest.fixture(scope="module")
def model_run():
    """The index on a 1.5 s task, the plant equal to the model; q(u) of a feedforward table u."""
    exp = build_experiment(compose_config([*INDEX, "hand.tf=1.5", *MODEL_PLANT]))
    rng = np.random.default_rng(0)
    zero = exp.learner.initial()["feedforward"]

    def q_of(u: np.ndarray) -> np.ndarray:
        return exp.run_trial({"feedforward": u}, 1, rng).signals["actual"]

    return exp, zero, q_of


def _fd_column(q_of, zero: np.ndarray, j: int, c: int) -> np.ndarray:
    up, down = zero.copy(), zero.copy()
    up[j, c] += STEP
    down[j, c] -= STEP
    return (q_of(up) - q_of(down)) / (2 * STEP)


def test_the_plant_model_declares_the_loop(model_run):
    exp, zero, _ = model_run
    plant = exp.plant_model()
    n = exp.t.size
    assert (plant.n_samples, plant.n_inputs, plant.dt, plant.shift) == (n, 3, 0.01, 1)
    assert (plant.memory_key, plant.error_signal, plant.trajectory_signal) == ("feedforward", "error", "actual")
    assert callable(plant.lifted) and plant.lifted_model().shape == (3 * (n - 1), 3 * (n - 1))
    assert plant.inertia_table().shape == (n, 3, 3)
    assert zero.shape == (n, 3)


@pytest.mark.parametrize(("j", "c"), [(100, 1), (147, 2)])  # at 1 s, and where the LQ gains fall to zero at tf
def test_the_lifted_model_matches_finite_differences_of_the_model(model_run, j, c):
    exp, zero, q_of = model_run
    G = exp.plant_model().lifted_model()
    m = exp.n_dof
    fd = _fd_column(q_of, zero, j, c)
    col = G[:, j * m + c].reshape(-1, m)
    assert np.all(fd[0] == 0)  # q(0) is the initial state
    np.testing.assert_allclose(fd[1:], col, rtol=0, atol=2e-5 * np.abs(col).max())
    # the cubic read of the feedforward table reaches one sample back: u(j) already moves q(j - 1)
    assert np.abs(col[j - 2]).max() > 1e-4 * np.abs(col).max() and np.all(col[: j - 2] == 0)


def test_the_model_along_its_own_path_matches_from_the_first_samples(model_run):
    exp, zero, q_of = model_run
    m = exp.n_dof
    G = exp.plant_model().linearised(q_of(zero))
    fd = _fd_column(q_of, zero, 3, 0)  # inside the initial transient, where q is far from q_d
    col = G[:, 3 * m].reshape(-1, m)
    np.testing.assert_allclose(fd[1:], col, rtol=0, atol=5e-5 * np.abs(col).max())


def test_the_interpolation_weights_are_uniform_signals():
    rng = np.random.default_rng(3)
    for n in (3, 4, 7, 40):
        table = rng.normal(size=(n, 2))
        W, first = interpolation_weights(n)
        signal = UniformSignal(0.0, 1.0, table)
        for i in range(n - 1):
            for f in (0.0, 0.3, 0.9):
                window = table[first[i] : first[i] + W.shape[2]]
                value = sum(f**r * (W[i, r] @ window) for r in range(4))
                np.testing.assert_allclose(value, signal(i + f), rtol=1e-12, atol=1e-12)


#: per law: the section's overrides, and the bound on E(5) / E(1) (measured on this task: pd_type_inertia 0.19,
#: norm_optimal 0.15, inverse_model 0.27). norm_optimal's default s = 1e-4 chases the initial error
#: (q(0) = 0 != q_d(0), which no feedforward of sensible size removes) with ~10 N m and diverges; s = 1000 rad^2/(N m)^2
#: keeps its steps to the learnable part.
LAWS = {
    "pd_type_inertia": ([], 0.3),
    "norm_optimal": (["learner.s=1000"], 0.3),
    "inverse_model": ([], 0.4),
}


@pytest.mark.parametrize("law", list(LAWS))
def test_a_law_picked_by_name_learns_on_the_index(law):
    overrides, bound = LAWS[law]
    exp = build_experiment(compose_config([*INDEX, "hand.tf=2.0", f"learner.name={law}", *overrides]))
    assert exp.learner_plant.shape == (201, 3)
    memory = exp.learner.initial()
    energies = []
    for k in range(1, 6):
        record = exp.run_trial(memory, k, np.random.default_rng(k))
        energies.append(record.metrics["total_error_E"])
        memory = exp.learner.update(memory, record, k)
        assert memory["feedforward"].shape == (201, 3) and np.all(np.isfinite(memory["feedforward"]))
    assert energies[-1] <= bound * energies[0], energies
    assert energies[1] < energies[0]


def test_the_default_law_is_the_inertia_weighted_pd_type():
    cfg = compose_config(["experiment=hand_ilc"])
    assert cfg.learner.name == "pd_type_inertia"
    assert (cfg.learner.kLP, cfg.learner.kLD, cfg.learner.gain_matrix) == (400.0, 2000.0, "inertia")
    assert law_spec("pd_type_inertia").config is PDTypeInertiaConfig


@pytest.mark.parametrize(("overrides", "key"), [
    (["learner.name=norm_optimal", "learner.kLD=5.0"], "learner.kLD"),
    (["learner.name=inverse_model", "learner.gain_matrix=identity"], "learner.gain_matrix"),
    (["learner.gamma=1.0"], "learner.gamma"),  # the default law, pd_type_inertia, has no gamma
    (["learner.name=pd_type_inertia", "+learner.step=2.0"], "learner.step"),
])
def test_a_key_of_another_law_is_refused_naming_it(overrides, key):
    with pytest.raises(ConfigError, match=rf"config key '{re.escape(key)}': is not a key of learner"):
        build_experiment(compose_config([*INDEX, "hand.tf=2.0", *overrides]))


def test_the_inertia_weighting_needs_a_plant_that_declares_it():
    plant = PlantModel(n_samples=20, n_inputs=2, dt=0.01, shift=1)
    with pytest.raises(ConfigError, match=r"learner\.gain_matrix"):
        build_learner({"name": "pd_type_inertia"}, plant)
    learner = build_learner({"name": "pd_type_inertia", "gain_matrix": "identity", "kLP": 0.5, "kLD": 0.0}, plant)
    assert learner.initial()["feedforward"].shape == (20, 2)


def test_a_lifted_model_too_large_to_build_is_refused_naming_the_law():
    check_lifted_size(2001, 3)  # the index at the default 20 s / 10 ms: 6000 x 6000, 288 MB
    with pytest.raises(ConfigError, match=r"learner\.name.*28000 x 28000"):
        check_lifted_size(2001, 14)  # all five fingers
