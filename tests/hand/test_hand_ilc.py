"""Experiment ``hand_ilc``: config composition, the inertia-weighted PD-type ILC law (its default), the learner's
purity and the learning target.

The trial manager is not used: the builder, run_trial and update are called directly, as the manager would.
"""

from __future__ import annotations

import copy
import itertools

import numpy as np
import pytest
from _support import compose_config
from omegaconf import OmegaConf

from ilcframe.errors import ConfigError
from ilcframe.experiment import build_experiment
from ilcframe.hand.ilc_model import PDTypeInertiaConfig, pd_type_update
from ilcframe.signals import TrialRecord


@pytest.fixture(scope="module")
def full_cfg():
    return compose_config(["experiment=hand_ilc"])


def test_config_composes(full_cfg):
    assert full_cfg.experiment_name == "hand_ilc"
    assert full_cfg.campaign.n_trials == 10
    assert full_cfg.hand.plant.mass_scale == 1.3 and full_cfg.hand.plant.viscous_friction > 0
    assert set(full_cfg.hand.fingers) == {"thumb", "index", "middle", "ring", "little"}
    assert {"kLP", "kLD"} <= set(full_cfg.learner)


def test_pd_type_update_is_eq7():
    rng = np.random.default_rng(0)
    u, e = rng.normal(size=(6, 2)), rng.normal(size=(6, 2))
    out = pd_type_update(u, e, 0.5, 1.0)
    for t in range(6):
        e_next = e[min(t + 1, 5)]
        np.testing.assert_allclose(out[t], u[t] + 0.5 * e_next + 1.0 * (e_next - e[t]), rtol=1e-15)
    gain = np.tile(np.array([[2.0, 1.0], [1.0, 3.0]]), (6, 1, 1))
    with_gain = pd_type_update(u, e, 0.5, 1.0, gain)
    np.testing.assert_allclose(with_gain - u, np.einsum("ij,tj->ti", gain[0], out - u), rtol=1e-14)


def _small_cfg(full_cfg, fingers=("thumb", "index"), tf=4.0):
    """Two fingers over a 4 s grasp: the full experiment's physics and gains, a tenth of its cost."""
    raw = OmegaConf.to_container(full_cfg, resolve=True)
    raw["hand"]["fingers"] = {k: v for k, v in raw["hand"]["fingers"].items() if k in fingers}
    raw["hand"]["tf"] = tf
    return OmegaConf.create(raw)


def test_ilc_reaches_target_and_update_is_pure(full_cfg):
    """Target: E at trial 10 <= 20 % of trial 1 (measured on this reduced set-up: ~0.15; full set-up 0.063)."""
    exp = build_experiment(_small_cfg(full_cfg))
    assert exp.primary_metric == "total_error_E" and exp.primary_metric in exp.metrics
    mem = exp.learner.initial()
    assert mem["feedforward"].shape == (401, 5)
    rng = np.random.default_rng(0)
    energies = []
    for k in range(1, 11):
        rec = exp.run_trial(mem, k, rng)
        assert isinstance(rec, TrialRecord) and set(exp.metrics) <= set(rec.metrics)
        energies.append(rec.metrics["total_error_E"])
        before = copy.deepcopy(mem)
        nxt = exp.learner.update(mem, rec, k)
        again = exp.learner.update(mem, rec, k)
        np.testing.assert_array_equal(nxt["feedforward"], again["feedforward"])  # pure
        np.testing.assert_array_equal(mem["feedforward"], before["feedforward"])  # inputs untouched
        mem = nxt
    assert energies[-1] <= 0.2 * energies[0]
    assert all(b < a for a, b in itertools.pairwise(energies))  # monotone on this task
    assert rec.signals["error"].shape == (401, 5)
    assert rec.info["channel_names"]["error"][:3] == ["thumb.q1", "thumb.q2", "index.q1"]


def test_trial_is_deterministic(full_cfg):
    exp = build_experiment(_small_cfg(full_cfg, fingers=("thumb",), tf=2.0))
    mem = exp.learner.initial()
    a = exp.run_trial(mem, 1, np.random.default_rng(1))
    b = exp.run_trial(mem, 1, np.random.default_rng(2))
    assert a.metrics == b.metrics


def test_bad_learner_and_memory(full_cfg):
    raw = OmegaConf.to_container(_small_cfg(full_cfg, fingers=("thumb",), tf=2.0))
    bad = copy.deepcopy(raw)
    bad["learner"]["kLP"] = -1.0
    with pytest.raises(ConfigError, match=r"learner\.kLP"):
        build_experiment(OmegaConf.create(bad))
    bad = copy.deepcopy(raw)
    bad["learner"]["q_filter_cutoff_hz"] = 80.0  # Nyquist is 50 Hz at dt = 0.01 s
    with pytest.raises(ConfigError, match="Nyquist"):
        build_experiment(OmegaConf.create(bad))
    exp = build_experiment(OmegaConf.create(raw))
    with pytest.raises(ValueError, match="expected"):
        exp.run_trial({"feedforward": np.zeros((10, 2))}, 1, np.random.default_rng(0))
    assert PDTypeInertiaConfig().gain_matrix == "inertia"
