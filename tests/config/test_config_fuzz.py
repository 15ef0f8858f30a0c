"""Property: every experiment of conf/experiment/, built the CLI's way under one bad override (a leaf, a list
element or a whole section set to a bad value of any type), either builds or raises an IlcError; a NaN or inf is
never accepted where the field does not document it (ilcframe.bench.fuzz has the machinery and the long run)."""

from __future__ import annotations

import functools

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ilcframe.bench import fuzz

EXPERIMENTS = fuzz.experiment_files()
LIMIT_S = 1.0  # an accepted override may start a long build (the whole-arm planner): cut short, counted as accepted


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
        assert t.leaves and t.sections, name


@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(case=cases())
def test_bad_override_builds_or_raises_ilc_error(case: fuzz.Case) -> None:
    outcome = target(case.experiment).build(case, LIMIT_S)
    assert outcome.kind in ("built", "slow", "rejected"), f"{case.experiment} {case.override}: {outcome.kind}: " \
                                                         f"{outcome.detail}"


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_a_scalar_section_is_a_config_error(experiment: str) -> None:
    t = target(experiment)
    for section in t.sections[:3]:
        case = fuzz.Case(experiment, f"{section}=abc", section, False)
        outcome = t.build(case, LIMIT_S)
        assert outcome.kind == "rejected", (case.override, outcome)
        assert "config key" in outcome.detail
