"""The validation layer (ilcframe.config.sections) and the inputs the config fuzzer found: each bad value is a
ConfigError naming the key, never a traceback; NaN is refused by every float field that does not document it."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import pytest
from _support import ROOT, run_cli

from ilcframe.bench import fuzz
from ilcframe.config.sections import NONFINITE_OK, NONFINITE_OK_KEYS, check, named_choice, typed_section
from ilcframe.errors import ConfigError


@dataclass(frozen=True)
class Inner:
    gain: float = 1.0
    limits: list[float] = field(default_factory=lambda: [0.0, 1.0])


@dataclass(frozen=True)
class Outer:
    dt_s: float = 0.01
    inner: Inner = field(default_factory=Inner)
    timeout_s: float = field(default=math.inf, metadata=NONFINITE_OK)  # inf: wait for ever
    name: str = "a"

    def __post_init__(self) -> None:
        check(self.dt_s > 0, "dt_s", f"must be > 0, got {self.dt_s}")


@pytest.mark.parametrize(("section", "key"), [
    ({"dt_s": math.nan}, "outer.dt_s"),
    ({"dt_s": -math.inf}, "outer.dt_s"),
    ({"inner": {"gain": math.inf}}, "outer.inner.gain"),
    ({"inner": {"limits": [0.0, math.nan]}}, "outer.inner.limits[1]"),
    ({"dt_s": "abc"}, "outer.dt_s"),
    ({"dt_s": -1.0}, "outer.dt_s"),
    ({"nope": 1}, "outer.nope"),
    ("abc", "outer"),
    ([1, 2], "outer"),
    (3.0, "outer"),
])
def test_bad_sections_raise_config_error_naming_the_key(section, key) -> None:
    with pytest.raises(ConfigError) as e:
        typed_section(section, Outer, "outer")
    assert e.value.key == key
    assert f"config key '{key}'" in str(e.value)


def test_a_scalar_section_says_which_keys_it_takes() -> None:
    with pytest.raises(ConfigError, match=r"must be a mapping of keys, got 'abc' \(allowed: a mapping with keys "
                                          r"dt_s, inner, timeout_s, name\)"):
        typed_section("abc", Outer, "outer")


def test_nonfinite_opt_out_is_honoured_and_registered() -> None:
    assert typed_section({"timeout_s": math.inf}, Outer, "outer").timeout_s == math.inf
    assert "outer.timeout_s" in NONFINITE_OK_KEYS


def test_named_choice() -> None:
    assert named_choice({"name": "a"}, "controller", ("a", "b")) == "a"
    with pytest.raises(ConfigError, match=r"config key 'controller': must be a mapping with a 'name'"):
        named_choice("abc", "controller", ("a", "b"))
    with pytest.raises(ConfigError, match=r"config key 'controller.name': unknown name 'c' \(allowed: a, b\)"):
        named_choice({"name": "c"}, "controller", ("a", "b"))


#: (experiment, override, the key the error must name): inputs that once gave tracebacks or passed as NaN
FOUND = [
    ("wholearm_asym_hexagon", "learner=no_such_law", "learner"),
    ("wholearm_asym_hexagon", "campaign=abc", "campaign"),
    ("wholearm_asym_hexagon", "mismatch=abc", "mismatch"),
    ("wholearm_asym_hexagon", "faults=abc", "faults"),
    ("tendon_tap_ilqg", "controller=abc", "controller"),
    ("tendon_tap_ilc", "controller=abc", "controller"),
    ("tendon_tap_ilc", "plant=abc", "plant"),
    ("tendon_tap_ilqg", "sim=abc", "sim"),
    ("finger", "plant=abc", "plant"),
    ("wholearm_asym_hexagon", "rig.left.com_m=abc", "rig.left.com_m"),
    ("wholearm_asym_hexagon", "object.com_m=abc", "object.com_m"),
    ("wholearm_asym_hexagon", "camera.intrinsics.cy=nan", "camera.intrinsics.cy"),
    ("wholearm_asym_hexagon", "object.rest_x_m=nan", "object.rest_x_m"),
    ("wholearm_asym_hexagon", "task.rig=nan", "task.rig"),
    ("wholearm_asym_hexagon", "task.object=regular_hexagon", "task.object"),
    ("tendon_tap_mppi", "controller.step_size=nan", "controller.step_size"),
    ("tendon_tap_ilqg", "controller.tol_rel=nan", "controller.tol_rel"),
    ("tendon_tap_ilqg", "tendon_finger.mcp_offset_deg=nan", "tendon_finger.mcp_offset_deg"),
    ("tendon_tap_ilqg", "tendon_finger.posture.fdp_y=[nan,7.5,2.97]", "tendon_finger.posture.fdp_y[0]"),
]


@functools.cache
def target(name: str) -> fuzz.Target:
    return fuzz.Target(name)


@pytest.mark.parametrize(("experiment", "override", "key"), FOUND)
def test_fuzzer_cases_are_config_errors(experiment, override, key) -> None:
    t = target(experiment)
    assert override.split("=")[0].split(".")[0] in t.sections, f"{experiment} has no section for {override}"
    outcome = t.build(fuzz.Case(experiment, override, key, "nan" in override), 300.0, validate_only=True)
    assert outcome.kind == "rejected", outcome
    assert f"config key '{key}" in outcome.detail, outcome.detail


def test_plan_file_that_does_not_exist_is_a_clear_error(tmp_path) -> None:
    t = target("wholearm_asym_hexagon")
    outcome = t.build(fuzz.Case(t.experiment, f"reference.plan.file={tmp_path}/nope", "reference.plan.file", False),
                      300.0, validate_only=True)  # 300 s: a hang guard; the build stops where its checks end
    assert outcome.kind == "rejected" and "does not exist" in outcome.detail, outcome


def test_cli_exits_2_for_a_scalar_learner(tmp_path) -> None:
    run = tmp_path / "run"
    p = run_cli(["learner=no_such_law", f"hydra.run.dir={run}"], cwd=ROOT)
    assert p.returncode == 2, p.stderr
    assert "config key 'learner'" in p.stderr and "Traceback" not in p.stderr
    assert not run.exists()


@pytest.mark.parametrize("override, key, hint", [
    ("campaign.n_trails=3", "campaign.n_trails", "did you mean 'n_trials'?"),
    ("experiment=fingr", "experiment", "did you mean 'finger'"),
    ("object=regular_hexgon", "object", "did you mean 'regular_hexagon'"),
])
def test_a_typo_gets_the_nearest_name(override, key, hint) -> None:
    from ilcframe.config.store import compose_config

    with pytest.raises(ConfigError) as err:
        compose_config("config", [override])
    assert err.value.key == key and hint in str(err.value)
    with pytest.raises(ConfigError) as far:  # nothing close: no guess
        compose_config("config", ["campaign.zzz=1"])
    assert "did you mean" not in str(far.value)


@dataclass(frozen=True)
class Checked:
    gain: float = 1.0

    def __post_init__(self) -> None:
        check(self.gain > 0, "gain", f"must be > 0, got {self.gain}")


@dataclass(frozen=True)
class TwoChecked:
    first: Checked = field(default_factory=Checked)
    second: Checked = field(default_factory=Checked)


def test_a_nested_sections_own_check_keeps_its_section_in_the_key() -> None:
    # the nested dataclass's __post_init__ names only "gain"; the error names where it sits, and which of the two
    # nested sections with such a field the config set
    with pytest.raises(ConfigError) as e:
        typed_section({"second": {"gain": -1.0}}, TwoChecked, "outer")
    assert e.value.key == "outer.second.gain"
    with pytest.raises(ConfigError) as e:
        typed_section({"first": {"gain": -2.0}}, TwoChecked, "outer")
    assert e.value.key == "outer.first.gain"


def test_the_planners_search_keys_are_named_in_full(tmp_path) -> None:
    r = run_cli(["planner.search.selection=voronoi"], cwd=tmp_path)
    assert r.returncode == 2
    assert "config key 'planner.search.selection'" in r.stderr + r.stdout
