"""The learner factory (ilcframe.learning.registry): laws by name, typed configs, plant models, entry points, and a
resumed finger campaign bit-identical to a straight one for every registered law."""

from __future__ import annotations

import dataclasses
import pickle
import sys

import numpy as np
import pytest
from _support import assert_runs_identical, compose_config

from ilcframe.errors import ConfigError
from ilcframe.learning import registry
from ilcframe.learning.learners import NormOptimalConfig, PDTypeConfig, PTypeConfig, QFilterConfig
from ilcframe.learning.lifted_laws import ConstrainedConfig, InverseModelConfig, SteepestDescentConfig
from ilcframe.learning.linearised import LinearisedNormOptimalConfig
from ilcframe.learning.model_free import ModelFreeConfig
from ilcframe.learning.registry import (
    LawSpec,
    PlantModel,
    build_learner,
    law_names,
    law_spec,
    learner_config,
    learner_section,
    register_law,
)
from ilcframe.runner.manager import TrialManager
from ilcframe.runner.resume import resume_config
from ilcframe.signals import TrialRecord

BUILTIN = {"p_type": PTypeConfig, "pd_type": PDTypeConfig, "norm_optimal": NormOptimalConfig,
           "inverse_model": InverseModelConfig, "steepest_descent": SteepestDescentConfig,
           "constrained": ConstrainedConfig, "norm_optimal_ltv": LinearisedNormOptimalConfig,
           "model_free": ModelFreeConfig}
N = 50


def _record(e: np.ndarray) -> TrialRecord:
    return TrialRecord(t=np.arange(e.shape[0]) * 0.01, signals={"error": e}, metrics={})


def test_the_builtin_laws_are_registered_with_their_config_classes():
    assert set(BUILTIN) <= set(law_names())
    for name, cls in BUILTIN.items():
        spec = law_spec(name)
        assert spec.name == name and spec.config is cls
        assert dataclasses.fields(cls)[0].name == "name" and cls().name == name
    assert law_spec("norm_optimal").needs_model and not law_spec("pd_type").needs_model
    for name, cls in BUILTIN.items():  # the Q-filter config is one class, shared (a bounded law has none)
        types = {f.name: f.type for f in dataclasses.fields(cls)}
        assert types.get("q_filter") in (QFilterConfig, "QFilterConfig") or name == "constrained"


def test_an_unknown_name_lists_the_registered_names_with_a_hint():
    with pytest.raises(ConfigError) as e:
        learner_config({"name": "pd_tipe"})
    msg = str(e.value)
    assert "config key 'learner.name'" in msg and "did you mean 'pd_type'" in msg
    assert all(n in msg.split("allowed:")[1] for n in BUILTIN)


def test_a_key_of_another_law_is_refused_naming_it():
    with pytest.raises(ConfigError, match=r"'learner.kLD': is not a key of learner 'p_type'"):
        learner_config({"name": "p_type", "kLD": 2.0})
    with pytest.raises(ConfigError, match=r"'learner.kLP': learning gain must be >= 0"):
        learner_config({"name": "pd_type", "kLP": -1.0})
    assert learner_config({"name": "p_type", "kLP": 0.5}) == PTypeConfig(kLP=0.5)
    assert learner_config(None, default="pd_type") == PDTypeConfig()


def test_a_composition_schema_default_of_another_law_is_left_out_but_a_changed_one_refused():
    schema = learner_section(("pd_type", "norm_optimal"), default="pd_type")
    assert schema().name == "pd_type" and {"kLP", "kLD", "qe", "s", "q_filter"} <= {f.name for f in
                                                                                    dataclasses.fields(schema)}
    composed = {"name": "norm_optimal", "kLP": 1.0, "kLD": 1.5, "qe": 2.0, "s": 1e-4,
                "q_filter": {"cutoff_hz": None, "order": 2}}
    assert learner_config(composed, schema=schema) == NormOptimalConfig(qe=2.0, q_filter=QFilterConfig(None))
    with pytest.raises(ConfigError, match=r"'learner.kLD': is not a key of learner 'norm_optimal'"):
        learner_config({**composed, "kLD": 2.0}, schema=schema)


def test_the_finger_composes_each_law_and_refuses_another_laws_key():
    from ilcframe.experiment import build_experiment

    for name, cls in BUILTIN.items():
        exp = build_experiment(compose_config(["experiment=finger", f"learner.name={name}"]))
        assert type(exp.cfg.learner) is cls
    with pytest.raises(ConfigError, match=r"'learner.qe': is not a key of learner 'pd_type'"):
        build_experiment(compose_config(["experiment=finger", "learner.qe=3"]))
    from ilcframe.finger.campaign import FingerLearnerSection

    assert pickle.loads(pickle.dumps(FingerLearnerSection())) == FingerLearnerSection()  # sweeps pickle configs


def test_laws_sharing_a_key_must_agree_on_its_default():
    @dataclasses.dataclass(frozen=True)
    class Other:
        name: str = "other_p"
        kLP: float = 2.0  # p_type's is 1.0

    register_law(LawSpec("other_p", Other, lambda cfg, plant: None))
    try:
        with pytest.raises(ValueError, match="kLP"):
            learner_section(("p_type", "other_p"), default="p_type")
    finally:
        registry._REGISTRY.pop("other_p")


def test_a_model_based_law_refuses_a_plant_that_declares_no_model():
    plant = PlantModel(n_samples=N, n_inputs=1, dt=0.01)
    with pytest.raises(ConfigError, match=r"'learner.name': learner 'norm_optimal' needs a model of the plant") as e:
        build_learner({"name": "norm_optimal"}, plant)
    assert "pd_type" in str(e.value)


def test_a_lifted_model_of_the_wrong_shape_is_refused():
    plant = PlantModel(n_samples=N, n_inputs=1, dt=0.01, lifted=np.eye(N), shift=1)
    with pytest.raises(ValueError, match=r"need \(49, 49\)"):
        plant.lifted_model()


@pytest.mark.parametrize("name", sorted(BUILTIN))
def test_every_law_updates_purely_and_learns_on_its_model(name):
    # a first-order lag y(t+1) = 0.9 y(t) + 0.1 u(t): e = r - G u, G lower-triangular (shift 1)
    h = 0.1 * 0.9 ** np.arange(N - 1)
    G = np.array([[h[i - j] if i >= j else 0.0 for j in range(N - 1)] for i in range(N - 1)])
    plant = PlantModel(n_samples=N, n_inputs=1, dt=0.01, lifted=lambda: G, shift=1, linearised=lambda x: G,
                       trajectory_signal="error")  # an LTI plant: its linearisation along any trajectory is G
    section = {"name": name} if name == "constrained" else {"name": name, "q_filter": {"cutoff_hz": None}}
    learner = build_learner(section, plant)
    r = np.sin(np.linspace(0, np.pi, N))[:, None]
    memory = learner.initial()
    assert memory["feedforward"].shape == (N, 1) and not memory["feedforward"].any()
    errs = []
    for k in range(1, 6):
        y = np.concatenate([[0.0], G @ memory["feedforward"][:-1, 0]])[:, None]
        e = r - y
        errs.append(float(np.sqrt(np.mean(e[1:] ** 2))))
        before = {key: v.copy() for key, v in memory.items()}
        nxt = learner.update(memory, _record(e), k)
        assert all(np.array_equal(memory[key], before[key]) for key in memory)  # the memory given is not touched
        assert np.array_equal(nxt["feedforward"], learner.update(before, _record(e), k)["feedforward"])  # pure
        fresh = build_learner(section, plant)  # no state on the instance: a new one (a resume) gives the same bits
        assert all(np.array_equal(v, fresh.update(before, _record(e), k)[key]) for key, v in nxt.items())
        memory = nxt
    assert errs[-1] < errs[0]  # tolerance: only the direction (each law reduces the error on its own model)


def test_a_package_offers_a_law_through_the_entry_point_group_imported_only_when_asked(tmp_path, monkeypatch):
    from importlib.metadata import EntryPoint

    (tmp_path / "lab_laws.py").write_text(
        "from ilcframe.learning.learners import PTypeConfig, build_p_type\n"
        "from ilcframe.learning.registry import LawSpec\n"
        "import dataclasses\n"
        "@dataclasses.dataclass(frozen=True)\n"
        "class HalfP:\n"
        "    name: str = 'half_p'\n"
        "    kLP: float = 1.0\n"
        "def register():\n"
        "    return LawSpec('half_p', HalfP, lambda cfg, plant: build_p_type(PTypeConfig(kLP=cfg.kLP / 2), plant))\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    real = registry._entry_points
    monkeypatch.setattr(registry, "_entry_points", lambda: {
        **real(), "half_p": EntryPoint("half_p", "lab_laws:register", registry.ENTRY_POINT_GROUP)})
    assert "half_p" in law_names() and "lab_laws" not in sys.modules  # listed, not imported
    learner = build_learner({"name": "half_p", "kLP": 0.5}, PlantModel(n_samples=N, n_inputs=1, dt=0.01))
    assert "lab_laws" in sys.modules
    nxt = learner.update(learner.initial(), _record(np.ones((N, 1))), 1)
    # u_2 = Q[kLP / 2 * e(t+1)] = 0.25 everywhere: a constant passes the zero-phase low-pass unchanged (allclose's
    # default tolerance, 1e-8 relative: the filter's edge padding reproduces a constant to rounding)
    assert np.allclose(nxt["feedforward"], 0.25)


#: every law by name, and the constrained law with bounds that bind on the finger (its feedforward peaks near 0.3 N m)
RESUME_CASES = {**{name: [f"learner.name={name}"] for name in BUILTIN},
                "constrained_bounded": ["learner.name=constrained", "learner.u_min=-0.2", "learner.u_max=0.2",
                                        "learner.rate_max=20.0"]}


@pytest.mark.parametrize("case", sorted(RESUME_CASES))
def test_a_resumed_finger_campaign_is_bit_identical_for_every_law(case, tmp_path):
    cfg = ["experiment=finger", "campaign.progress=false", *RESUME_CASES[case]]
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    assert TrialManager.start(straight, compose_config([*cfg, "campaign.n_trials=4"])).run().n_completed == 4
    assert TrialManager.start(resumed, compose_config([*cfg, "campaign.n_trials=2"])).run().n_completed == 2
    container = resume_config(resumed, ["campaign.n_trials=4"])
    assert TrialManager.open(resumed, container).run().n_completed == 4
    assert_runs_identical(straight, resumed, 4)
