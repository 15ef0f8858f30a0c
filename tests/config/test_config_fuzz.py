"""Properties of the config fuzzer's cases (ilcframe.bench.fuzz), each built the CLI's way as a validation-only
build (ilcframe.config.validate_only: the build stops where its checks end, before the whole-arm planner's search),
so what is checked depends on the config alone, never on the machine's speed:

- every experiment of conf/experiment/ under one bad override (a leaf, a list element or a whole section set to a
  bad value of any type) either builds (or validates) or raises an IlcError; a NaN or inf is never accepted where
  the field does not document it;
- every numeric key set just outside its documented range (a field's declared ``ranged(...)``, or nonnegative by
  its name: a count, a limit, a tolerance, a duration, a size) and every bool key set to a number is refused with a
  ConfigError naming the key.

The long run, with full (time-limited) builds: ``python -m ilcframe.bench fuzz --examples 5000``.
"""

from __future__ import annotations

import functools

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ilcframe.bench import fuzz
from ilcframe.config.sections import Range

EXPERIMENTS = fuzz.experiment_files()
#: only a guard against a hang (a validation-only build takes well under a second): never the point of a test
HANG_GUARD_S = 300.0


@functools.cache
def target(name: str) -> fuzz.Target:
    return fuzz.Target(name)


@st.composite
def cases(draw) -> fuzz.Case:
    t = target(draw(st.sampled_from(EXPERIMENTS)))
    where = draw(st.sampled_from(["leaf", "leaf", "element", "section"] if t.lists else ["leaf", "section"]))
    if where == "section":
        key, value = draw(st.sampled_from(t.sections)), draw(st.sampled_from(fuzz.BAD_VALUES))
        return fuzz.Case(t.experiment, f"{key}={value}", key, value in fuzz.NONFINITE)
    if where == "element":
        key = draw(st.sampled_from(sorted(t.lists)))
        index = draw(st.integers(0, t.lists[key] - 1))
        return t.element_case(key, index, draw(st.sampled_from(fuzz.BAD_ELEMENTS)))
    key, value = draw(st.sampled_from(t.leaves)), draw(st.sampled_from(fuzz.BAD_VALUES))
    return fuzz.Case(t.experiment, f"{key}={value}", key, value in fuzz.NONFINITE)


def test_every_experiment_is_fuzzable() -> None:
    assert len(EXPERIMENTS) >= 5
    for name in EXPERIMENTS:
        t = target(name)
        assert t.leaves and t.sections and t.range_cases, name


@pytest.mark.parametrize("experiment", [e for e in EXPERIMENTS if e.startswith("wholearm_")])
def test_a_whole_arm_build_stops_where_its_checks_end(experiment: str) -> None:
    # an accepted override reaches the planner's search and stops there (no plan is made, none is read: the build
    # runs in an empty working directory, whatever plan cache the caller's has)
    case = fuzz.Case(experiment, "campaign.n_trials=3", "campaign.n_trials", False)
    outcome = target(experiment).build(case, HANG_GUARD_S, validate_only=True)
    assert outcome.kind == "validated" and "planner's search" in outcome.detail, outcome


@pytest.mark.slow
@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(case=cases())
def test_bad_override_builds_or_raises_ilc_error(case: fuzz.Case) -> None:
    outcome = target(case.experiment).build(case, HANG_GUARD_S, validate_only=True)
    assert outcome.kind in ("built", "validated", "rejected"), f"{case.experiment} {case.override}: {outcome.kind}: " \
                                                               f"{outcome.detail}"


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_a_scalar_section_is_a_config_error(experiment: str) -> None:
    t = target(experiment)
    for section in t.sections[:3]:
        case = fuzz.Case(experiment, f"{section}=abc", section, False)
        outcome = t.build(case, HANG_GUARD_S, validate_only=True)
        assert outcome.kind == "rejected", (case.override, outcome)
        assert "config key" in outcome.detail


@pytest.mark.parametrize("experiment", [pytest.param(e, marks=pytest.mark.slow) if e == "wholearm_asym_hexagon" else e
                                        for e in EXPERIMENTS])  # the first whole-arm one holds most of their keys
def test_a_value_outside_its_documented_range_is_a_config_error_naming_the_key(experiment: str) -> None:
    # each (key, schema field, value) once: in the first experiment (in file order) that has it
    earlier = {(c.override, c.rule) for name in EXPERIMENTS[: EXPERIMENTS.index(experiment)]
               for c in target(name).range_cases}
    t = target(experiment)
    todo = [c for c in t.range_cases if (c.override, c.rule) not in earlier]
    wrong = []
    for case in todo:
        outcome = t.build(case, 0, validate_only=True)  # in this process: each stops at its first check or stage
        if outcome.kind != "rejected":
            wrong.append(f"{case.override}: {outcome.detail}")
    assert not wrong, f"{len(wrong)} of {len(todo)} out-of-range values not refused by name:\n" + "\n".join(wrong)


@pytest.mark.parametrize(("experiment", "override", "rule"), [
    ("tendon_tap_mppi", "controller.warmup_iterations=-1", "declared >= 0 (MppiTapConfig.warmup_iterations)"),
    ("tendon_tap_fbsde", "controller.torch_threads=0", "declared >= 1 (FbsdeTapConfig.torch_threads)"),
    ("wholearm_asym_hexagon", "rig.mechanics.limit_velocity_finger=-1", "bool (MechanicsConfig.limit_velocity_finger)"),
    ("wholearm_asym_hexagon", "rig.tau_limit_Nm=-1.0", "by its name: >= 0 (RigConfig.tau_limit_Nm)"),
    ("finger", "campaign.n_trials=-1", "by its name: >= 0 (CampaignConfig.n_trials)"),
    ("wholearm_asym_hexagon", "planner.search.seed=-1", "declared >= 0 (SearchConfig.seed)"),
])
def test_the_range_cases_include_the_known_gaps(experiment: str, override: str, rule: str) -> None:
    # the cases the range test must meet (each was accepted once), with where their range comes from
    (case,) = [c for c in target(experiment).range_cases if c.override == override]
    assert case.rule == rule and case.expect_key == override.split("=")[0]
    outcome = target(experiment).build(case, 0, validate_only=True)
    assert outcome.kind == "rejected" and fuzz.names_key(outcome.detail, case.expect_key), outcome


def test_a_range_case_that_is_accepted_is_reported_as_out_of_range() -> None:
    # the check can fail: a case expecting a refusal that the build does not give
    t = target("finger")
    case = fuzz.Case("finger", "campaign.n_trials=3", "campaign.n_trials", False, "campaign.n_trials", "test")
    assert t.build(case, 0, validate_only=True).kind == "out_of_range"
    wrong_key = fuzz.Case("finger", "campaign.n_trials=-1", "campaign.n_trials", False, "campaign.seed", "test")
    assert t.build(wrong_key, 0, validate_only=True).kind == "out_of_range"


def test_names_key_and_range_bounds() -> None:
    key = "planner.search.travel_max_deg"
    assert fuzz.names_key(f"config key '{key}': must be > 0", key)
    assert fuzz.names_key("config key 'planner.search.travel_min_deg': needs 0 < min <= travel_max_deg", key)
    assert fuzz.names_key("config key 'planner.search': travel_max_deg must be > 0", key)
    assert not fuzz.names_key("config key 'planner.search.travel_min_deg': must be > 0", key)
    assert not fuzz.names_key("config key 'rig.tau_limit_Nm': travel_max_deg", key)  # another section
    assert not fuzz.names_key("plan file x.json does not exist", key)
    r = Range(ge=1, le=8)
    assert r.outside(integer=True) == [0, 9] and not any(map(r.contains, r.outside(integer=True)))
    assert Range(gt=0).outside(integer=False) == [0.0] and Range(ge=0).outside(integer=False) == [-1e-3]
    assert Range(gt=0, lt=1).text() == "> 0 and < 1" and r.contains(1) and r.contains(8)
